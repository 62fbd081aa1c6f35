import json
import pickle
import time
import tomllib
from pathlib import Path

import pytest

from yadecal.calibration.target.lab_target import resolve_target
from yadecal.config import (
    MATERIAL_PARAMETERS,
    Config,
    ConfigError,
    astm_warning,
    density_friction_warning,
    load_config,
    parse_config,
    printable,
)
from yadecal.parameter import COHESION_PARAMETERS, Parameter

BAD_CONFIGS = sorted((Path(__file__).parent / "bad_configs").glob("*.toml"))

# Solid fraction 450 * (4/3)pi(1 mm)^3 / (15 mm)^3 = 0.559, and the largest diameter,
# 2.4 mm (2.6 mm with the default fuzz), stays below 15 mm / 5.
MINIMAL = """\
[box]
length = 0.015
width = 0.015
height = 0.015

[particles]
count = 450
radius = 0.001
radius_rel_fuzz = 0.2
density = 2600

[material]
young = 5e7
friction_deg = 25

[shear]
normal_stresses = [10e3, 20e3, 30e3]
velocity = 0.02
displacement = 0.002
"""

FULL = (
    MINIMAL
    + """
[yade]
executable = "yade-2023"
threads = 4

[target]
phi_deg = 31
c_pa = 1500
phi_tol_deg = 0.5
c_tol_pa = 100
strength = "residual"

[calibration]
method = "joint"

[calibration.parameters.friction_deg]
start = 25
min = 10
max = 40

[calibration.parameters.cohesion]
start = 0
min = 0
max = 5000

[executor]
kind = "dask"
address = "tcp://scheduler:8786"
"""
)


@pytest.fixture
def minimal(tmp_path) -> Config:
    path = tmp_path / "minimal.toml"
    path.write_text(MINIMAL)
    return load_config(path)


@pytest.fixture
def full() -> Config:
    return parse_config(tomllib.loads(FULL), "full.toml")


def test_minimal_config_fills_in_defaults(minimal):
    assert minimal.yade.executable == "yade"
    assert (minimal.yade.threads, minimal.yade.timeout_s) == (1, 1800.0)
    assert minimal.material.poisson == 0.3
    assert minimal.material.normal_cohesion == minimal.material.shear_cohesion == 0.0
    assert (minimal.material.rolling_eta, minimal.material.rolling_stiffness) == (0.0, 2.0)
    assert minimal.walls.friction_deg == 0.0
    shear = minimal.shear
    assert (shear.repeats, shear.seed, shear.log_points) == (1, 1, 100)
    assert (shear.damping, shear.timestep_safety) == (0.2, 0.5)
    assert minimal.target is None and minimal.calibration is None
    assert (minimal.executor.kind, minimal.executor.jobs, minimal.executor.address) == (
        "local",
        None,
        None,
    )


def test_integers_become_floats_where_numbers_are_expected(minimal):
    assert type(minimal.particles.density) is float
    assert minimal.shear.normal_stresses == (10e3, 20e3, 30e3)
    assert type(minimal.particles.count) is int


def test_fuzz_defaults_when_omitted():
    data = tomllib.loads(MINIMAL.replace("radius_rel_fuzz = 0.2\n", ""))
    assert parse_config(data, "x.toml").particles.radius_rel_fuzz == 0.3


def test_full_config(full):
    assert full.source == "full.toml"
    assert full.target.strength == "residual"
    assert full.calibration.method == "joint"
    assert full.calibration.max_simulations == 300
    assert full.calibration.parameters == (
        Parameter("friction_deg", 25.0, 10.0, 40.0),
        Parameter("cohesion", 0.0, 0.0, 5000.0, "log"),
    )
    assert full.executor.address == "tcp://scheduler:8786"


def test_with_parameters_replaces_values_and_keeps_the_original(minimal):
    changed = minimal.with_parameters(friction_deg=30, cohesion=500)
    assert changed.material.friction_deg == 30.0
    assert changed.material.normal_cohesion == changed.material.shear_cohesion == 500.0
    assert minimal.material.friction_deg == 25.0
    assert changed.box == minimal.box


def test_with_parameters_rejects_unknown_and_conflicting_names(minimal):
    with pytest.raises(ValueError, match="did you mean 'friction_deg'"):
        minimal.with_parameters(friction=30)
    with pytest.raises(ValueError, match="normal_cohesion"):
        minimal.with_parameters(cohesion=1, normal_cohesion=2)


def test_with_parameters_moves_the_fill_s_friction_in_the_preparation(minimal):
    moved = minimal.with_parameters(preparation_friction_deg=12, friction_deg=30)
    assert moved.preparation.friction_deg == 12.0 and moved.material.friction_deg == 30.0
    assert minimal.preparation.friction_deg is None  # the original is kept


def test_to_dict_round_trips_through_parse_config(minimal, full):
    for config in (minimal, full):
        data = config.to_dict()
        json.dumps(data)
        assert parse_config(data, config.source) == config
    assert "target" not in minimal.to_dict()
    assert "address" not in minimal.to_dict()["executor"]
    jobqueue = {"kind": "slurm", "cores": 4, "memory": "8GB", "walltime": "01:00:00",
                "job_script_prologue": ["module load yade"]}
    data = minimal.to_dict() | {"executor": {"kind": "dask", "jobqueue": jobqueue}}
    queued = parse_config(data, minimal.source)
    assert queued.executor.jobqueue.job_script_prologue == ("module load yade",)
    assert parse_config(queued.to_dict(), minimal.source) == queued


def test_to_dict_keeps_a_parameter_scale(full):
    """A campaign's base and a journal's fingerprint are built from to_dict: a scale set in the
    config must survive it."""
    data = full.to_dict()
    data["calibration"]["parameters"]["cohesion"]["scale"] = "log"
    scaled = parse_config(data, full.source)
    assert parse_config(scaled.to_dict(), full.source) == scaled
    assert scaled.to_dict()["calibration"]["parameters"]["cohesion"]["scale"] == "log"


def test_parameter_names():
    assert "friction_deg" in MATERIAL_PARAMETERS and "cohesion" in MATERIAL_PARAMETERS
    assert COHESION_PARAMETERS <= set(MATERIAL_PARAMETERS)


def test_error_format_and_pickling():
    err = ConfigError("a.toml", "box.length", "expected a number > 0, got -1")
    assert str(err) == "a.toml: box.length: expected a number > 0, got -1"
    copy = pickle.loads(pickle.dumps(err))
    assert (copy.source, copy.key, copy.message) == (err.source, err.key, err.message)


def test_unreadable_file_is_reported_on_file_key(tmp_path):
    with pytest.raises(ConfigError) as caught:
        load_config(tmp_path / "missing.toml")
    assert caught.value.key == "(file)"


def test_corpus_is_large_enough():
    assert len(BAD_CONFIGS) >= 379


@pytest.mark.parametrize("path", BAD_CONFIGS, ids=lambda path: path.stem)
def test_bad_config_names_the_key(path):
    """Files start with '# expect: KEY', optionally '# message: TEXT' the message contains."""
    header = dict(
        line[2:].split(": ", 1) for line in path.read_text().splitlines() if line.startswith("# ")
    )
    with pytest.raises(ConfigError) as caught:
        resolve_target(load_config(path))  # a lab file's mistakes show once it is read
    err = caught.value
    assert printable(err.key) == header["expect"]  # the header holds the key as printed
    assert str(err).startswith(f"{path}: ")
    assert "\n" not in str(err)
    assert header.get("message", "") in err.message


def test_distinct_values_are_checked_in_linear_time():
    """A list scan per value took 21 s for 40,000 normal stresses; this would take hours."""
    from yadecal.schema import Invalid, Number, NumberList

    check = NumberList(Number(0, lo_open=True), 10**6)
    values = [1.0 + i for i in range(200_000)]
    started = time.perf_counter()
    assert len(check(values, "k")) == 200_000
    with pytest.raises(Invalid, match="got 1 twice"):
        check(values + [1], "k")
    assert time.perf_counter() - started < 5


def test_printable_escapes_what_a_terminal_would_act_on():
    assert printable("box.length") == "box.length"
    assert printable("a\nb\x1b]0;t\x07\tc\u202e\u2028\x00é") == (
        "a\\nb\\x1b]0;t\\x07\\tc\\u202e\\u2028\\x00é")
    err = ConfigError("f\n.toml", "shear.se\ned", "got '\x1b'")
    assert str(err) == "f\\n.toml: shear.se\\ned: got '\\x1b'"


@pytest.mark.parametrize("value", [0, 9, 10, 99, 100, 10**20 - 1, 10**20, -(10**400), 2**70,
                                   16**4000 - 1], ids=lambda value: f"{value.bit_length()}_bits")
def test_integers_are_shown_without_str(value):
    from yadecal.schema import digits, show

    count = len(str(abs(value))) if abs(value) < 10**4000 else 4817
    assert digits(value) == count
    assert show(value) == (str(value) if count <= 20 else f"an integer of {count} digits")


def test_a_box_below_astm_proportions_is_warned_about_not_refused():
    campaigns = Path(__file__).parent.parent / "campaigns"
    tiny = load_config(campaigns / "tiny.toml")
    assert "ASTM D3080" in astm_warning(tiny) and "5.0 largest diameters" in astm_warning(tiny)
    assert astm_warning(load_config(campaigns / "astm.toml")) is None


def test_a_density_target_that_cannot_see_the_friction_is_warned_about():
    """Poured at a fixed friction, every sample packs alike: a density target then cannot
    identify friction_deg (the ASTM configs pour at 15 deg; the lab-density one at its own)."""
    configs = Path(__file__).parent.parent / "benchmarks" / "configs"
    fixed = load_config(configs / "astm_three_calibration.toml")
    warning = density_friction_warning(fixed)
    assert "fills every sample at 15 deg" in warning and "friction_deg" in warning
    own = resolve_target(load_config(configs / "lab_density_calibration.toml")).config
    assert own.target.bulk_density_kg_m3 is not None and density_friction_warning(own) is None
    assert density_friction_warning(load_config(configs / "lab_astm_calibration.toml")) is None


@pytest.mark.parametrize("porosity", [0.27, 0.42, 0.59])
def test_a_porosity_spheres_can_pack_is_read_as_given(porosity):
    data = tomllib.loads(MINIMAL) | {"preparation": {"porosity": porosity}}
    assert parse_config(data, "scene.toml").preparation.porosity == porosity


@pytest.mark.parametrize(("porosity", "hint"), [
    (0.26, "densest packing"), (0.7, "solid fraction, write porosity = 0.3"),
    (1.5, "no void fraction"), (30, "not a percent: porosity = 0.3"), (True, "got boolean"),
])
def test_a_porosity_spheres_cannot_pack_is_refused_with_what_it_may_mean(porosity, hint):
    data = tomllib.loads(MINIMAL) | {"preparation": {"porosity": porosity}}
    with pytest.raises(ConfigError) as caught:
        parse_config(data, "scene.toml")
    assert caught.value.key == "preparation.porosity"
    assert hint in caught.value.message, caught.value.message
