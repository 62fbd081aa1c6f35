"""`yadecal init`: the written config loads and renders, and each of its choices follows the
rule its comment states (asserted on the written values). No YADE."""

from __future__ import annotations

import math
import tomllib
from pathlib import Path

import pytest
from click.testing import CliRunner

from tests.conftest import ROOT
from tests.init_sheets import curves_sheet, jenike_sheet, line_sheet
from yadecal.calibration.init.init_entries import (
    PRESHEAR_WINDOWS,
    TRAVEL_SHARE,
    VELOCITY_MARGIN,
    YOUNG_PER_STRESS,
)
from yadecal.calibration.init.init_scene import ANNULAR_CORE_DIAMETERS, FILL
from yadecal.calibration.init.init_target import BOND_PER_C, SMOOTH_SPHERES_PHI_DEG
from yadecal.calibration.init.toml_writer import Entry, render_toml, toml_value
from yadecal.calibration.target.lab_target import resolve_target
from yadecal.cli import main
from yadecal.config import (
    _MAX_FILL,
    _MIN_FILL,
    ASTM_HEIGHT_PER_DIAMETER,
    ASTM_MIN_DIAMETER,
    ASTM_SIDES_PER_DIAMETER,
    astm_warning,
    load_config,
)
from yadecal.sim.runner import QUASI_STATIC_BOUND
from yadecal.sim.scripts import render_shear_script

LAB_EXAMPLES = [  # every shipped lab sheet, with its sieve table where it has one
    (ROOT / "campaigns/lab_example/lab_tests.csv", ROOT / "campaigns/lab_example/sieve.csv"),
    (ROOT / "benchmarks/results/lab_astm_lab.csv", ROOT / "benchmarks/configs/lab_astm_sieve.csv"),
    (ROOT / "benchmarks/results/lab_density_lab.csv", None),
]


def init(tmp_path: Path, lab: Path, *args, name: str = "config.toml"):
    out = tmp_path / name
    result = CliRunner().invoke(main, ["init", "--lab", str(lab), "--output", str(out),
                                       "--cores", "2", *map(str, args)])
    assert result.exit_code == 0, result.output
    return out, result.output


def written(out: Path):
    config = resolve_target(load_config(out)).config
    return config, tomllib.loads(out.read_text())


@pytest.mark.parametrize(("lab", "sieve"), LAB_EXAMPLES, ids=lambda p: p and p.stem)
def test_each_shipped_lab_example_gives_a_config_that_loads_and_renders(tmp_path, lab, sieve):
    args = ("--sieve", sieve) if sieve else ()
    out, printed = init(tmp_path, lab, *args, "--particles", "5000")
    config, _ = written(out)
    script = render_shear_script(config, config.shear.normal_stresses[0], config.shear.seed)
    compile(script, "shear.py", "exec")
    assert astm_warning(config) is None
    assert "calibrate --plan" in printed
    done = CliRunner().invoke(main, ["render", str(out), "--normal-stress", "1e4"])
    assert done.exit_code == 0, done.output


def rendered(config) -> str:
    """The config's test script at its first normal stress: rendered and compiled, no YADE."""
    script = render_shear_script(config, config.shear.normal_stresses[0], config.shear.seed,
                                 mode="test")
    compile(script, "shear.py", "exec")
    return script


@pytest.mark.parametrize("shape", ["rectangular", "circular", "annular"])
def test_a_sheet_per_cell_kind_loads_and_renders_in_the_smallest_astm_cell(tmp_path, shape):
    lab = line_sheet(tmp_path / "lab.csv", 25.0, 3000.0)
    out, _ = init(tmp_path, lab, "--cell", shape, "--particles", "8000")
    config, _ = written(out)
    rendered(config)
    box, largest = config.box, config.particles.largest_diameter()
    assert box.shape == shape and config.particles.count <= 8000
    assert ASTM_SIDES_PER_DIAMETER <= box.narrowest() / largest < ASTM_SIDES_PER_DIAMETER + 0.5 \
        or (shape == "circular" and box.diameter == ASTM_MIN_DIAMETER)
    assert box.height / largest >= ASTM_HEIGHT_PER_DIAMETER
    assert astm_warning(config) is None


def test_the_smallest_annulus_follows_its_stated_rules(tmp_path):
    lab = line_sheet(tmp_path / "lab.csv", 25.0, 3000.0)
    out, _ = init(tmp_path, lab, "--cell", "annular", "--particles", "8000")
    config, data = written(out)
    box, largest = config.box, config.particles.largest_diameter()
    text = out.read_text()
    # the core: ANNULAR_CORE_DIAMETERS largest diameters, rounded up to 0.1 mm
    core = ANNULAR_CORE_DIAMETERS * largest
    assert core * (1 - 1e-9) <= box.inner_diameter < core + 1e-4
    assert f"a narrow core, {ANNULAR_CORE_DIAMETERS} largest diameters" in text
    # the width: ASTM_SIDES_PER_DIAMETER largest diameters, the height ASTM_HEIGHT_PER_DIAMETER
    width = (box.outer_diameter - box.inner_diameter) / 2
    assert ASTM_SIDES_PER_DIAMETER * largest <= width < ASTM_SIDES_PER_DIAMETER * largest + 1e-4
    assert box.height >= ASTM_HEIGHT_PER_DIAMETER * largest
    # the count fills the annulus's volume, within the budget
    fill = config.particles.solid_volume() / (box.area() * box.height)
    assert config.particles.count <= 8000 and abs(fill - FILL) < 0.01
    # the travel: TRAVEL_SHARE of the width, along the mean circumference
    assert 0.9 * TRAVEL_SHARE * width <= config.shear.displacement <= TRAVEL_SHARE * width
    assert "lid_bars" not in data["box"] and "radial bars" in text


def test_a_lab_annulus_is_coarse_grained_to_the_budget(tmp_path):
    lab = line_sheet(tmp_path / "lab.csv", 25.0, 3000.0)
    sieve = ROOT / "campaigns/lab_example/sieve.csv"
    out, _ = init(tmp_path, lab, "--cell", "annular", "--sieve", sieve, "--inner-diameter",
                  "0.02", "--outer-diameter", "0.05", "--height", "0.01", "--particles", "15000")
    config, _ = written(out)
    box, particles = config.box, config.particles
    assert (box.inner_diameter, box.outer_diameter, box.height) == (0.02, 0.05, 0.01)
    assert particles.count <= 15000 and particles.size_scale > 1
    fill = particles.solid_volume() / (box.area() * box.height)
    assert abs(fill - FILL) < 0.02  # the annulus's volume, not a disc's
    assert box.narrowest() / particles.largest_diameter() >= ASTM_SIDES_PER_DIAMETER
    assert box.height / particles.largest_diameter() >= ASTM_HEIGHT_PER_DIAMETER
    rendered(config)


def test_the_lab_cell_is_coarse_grained_to_the_budget(tmp_path):
    lab = line_sheet(tmp_path / "lab.csv", 25.0, 3000.0)
    sieve = ROOT / "campaigns/lab_example/sieve.csv"
    out, _ = init(tmp_path, lab, "--sieve", sieve, "--length", "0.03", "--width", "0.03",
                  "--height", "0.02", "--particles", "3000")
    config, data = written(out)
    assert (config.box.length, config.box.width, config.box.height) == (0.03, 0.03, 0.02)
    particles = config.particles
    assert particles.count <= 3000 and particles.size_scale > 1
    # the least scale: 1% smaller and the budget would not fill the cell
    fill = particles.solid_volume() / (config.box.area() * config.box.height)
    assert _MIN_FILL < fill < _MAX_FILL and abs(fill - FILL) < 0.02
    assert particles.count * (1.01 ** 3) > 3000 * fill / FILL * 0.98
    assert config.box.narrowest() / particles.largest_diameter() >= ASTM_SIDES_PER_DIAMETER
    assert data["particles"]["psd_file"].endswith("sieve.csv")


def test_stresses_and_repeats_follow_the_sheet(tmp_path):
    lab = line_sheet(tmp_path / "lab.csv", 25.0, 3000.0)
    config, _ = written(init(tmp_path, lab)[0])
    assert config.shear.normal_stresses == (10e3, 20e3, 30e3, 40e3)
    assert config.shear.repeats == 2  # samples A and B at each stress


def test_the_velocity_meets_the_quasi_static_bound_at_the_lowest_stress(tmp_path):
    lab = line_sheet(tmp_path / "lab.csv", 25.0, 3000.0)
    config, _ = written(init(tmp_path, lab)[0])
    particles, shear = config.particles, config.shear
    diameter = 2 * particles.mean_radius()
    band = min(10 * diameter, config.box.height)
    inertial = (shear.velocity / band * diameter
                * math.sqrt(particles.density / min(shear.normal_stresses)))
    assert VELOCITY_MARGIN * QUASI_STATIC_BOUND * 0.9 <= inertial
    assert inertial <= VELOCITY_MARGIN * QUASI_STATIC_BOUND


def test_travel_is_a_tenth_of_the_span_and_the_stiffness_keeps_its_ratio(tmp_path):
    lab = line_sheet(tmp_path / "lab.csv", 25.0, 3000.0)
    config, _ = written(init(tmp_path, lab)[0])
    assert 0.09 * config.box.span() <= config.shear.displacement <= 0.1 * config.box.span()
    assert config.material.young >= YOUNG_PER_STRESS * max(config.shear.normal_stresses) * 0.95


def test_friction_always_cohesion_only_when_the_lab_c_is_above_its_error(tmp_path):
    cohesive = line_sheet(tmp_path / "c.csv", 25.0, 5000.0)
    config, data = written(init(tmp_path, cohesive, name="c.toml")[0])
    names = [p.name for p in config.calibration.parameters]
    assert names == ["friction_deg", "cohesion"]
    c = config.target.estimate.c_pa
    assert data["calibration"]["parameters"]["cohesion"]["start"] == pytest.approx(
        BOND_PER_C * c, rel=0.05)
    dry = line_sheet(tmp_path / "dry.csv", 25.0, 0.0)
    config, _ = written(init(tmp_path, dry, name="dry.toml")[0])
    assert [p.name for p in config.calibration.parameters] == ["friction_deg"]
    assert config.material.normal_cohesion == 0.0


def test_a_phi_smooth_spheres_cannot_reach_gets_rolling_resistance(tmp_path):
    steep = line_sheet(tmp_path / "steep.csv", SMOOTH_SPHERES_PHI_DEG + 8, 0.0)
    config, _ = written(init(tmp_path, steep)[0])
    assert config.target.estimate.phi_deg > SMOOTH_SPHERES_PHI_DEG
    names = [p.name for p in config.calibration.parameters]
    assert "rolling_eta" in names and "friction_deg" in names


def test_a_density_calibrates_the_fill_and_consolidates_at_it(tmp_path):
    lab = line_sheet(tmp_path / "lab.csv", 25.0, 3000.0, density=True)
    config, _ = written(init(tmp_path, lab)[0])
    assert config.target.bulk_density_kg_m3 is not None
    assert config.preparation.friction_deg is None and config.preparation.consolidate_at_friction
    fill = {p.name: p for p in config.calibration.parameters}["preparation_friction_deg"]
    assert (fill.min, fill.start, fill.max) == (2.0, 20.0, 45.0)
    plain = line_sheet(tmp_path / "plain.csv", 25.0, 3000.0)
    config, _ = written(init(tmp_path, plain, name="plain.toml")[0])
    assert config.preparation.friction_deg == config.material.friction_deg


def test_tolerances_are_left_to_the_sheet_and_stated(tmp_path):
    lab = line_sheet(tmp_path / "lab.csv", 25.0, 3000.0)
    out, _ = init(tmp_path, lab)
    text = out.read_text()
    assert "\nphi_tol_deg" not in text and "\nc_tol_pa" not in text
    config, _ = written(out)
    assert f"phi_tol_deg = {config.target.phi_tol_deg:.3g}" in text


def test_a_jenike_sheet_gives_the_jenike_procedure(tmp_path):
    lab = jenike_sheet(tmp_path / "locus.csv", 30.0, 1500.0)
    out, _ = init(tmp_path, lab, "--cell", "circular")
    config, data = written(out)
    assert config.shear.procedure == "jenike"
    assert config.shear.preshear_normal_stress == 10e3
    assert config.shear.normal_stresses == (2e3, 4e3, 6e3, 8e3)
    assert config.shear.repeats == 3
    assert "ASTM D6128" in out.read_text() and "preshear_displacement" not in data["shear"]


def test_a_jenike_sheet_on_the_annular_cell_is_the_ring_shear_testers_procedure(tmp_path):
    lab = jenike_sheet(tmp_path / "locus.csv", 30.0, 1500.0)
    out, _ = init(tmp_path, lab, "--cell", "annular", "--particles", "8000")
    config, _ = written(out)
    shear, text = config.shear, out.read_text()
    assert shear.procedure == "jenike" and shear.preshear_normal_stress == 10e3
    assert "ring shear tester's procedure (ASTM D6773)" in " ".join(
        line.lstrip("# ") for line in text.splitlines())
    # long enough for a steady state: several windows, each a shear to failure's travel,
    # more than the half span a split cell would allow for both together
    assert shear.steady_window() == shear.displacement
    assert shear.preshear_travel() == pytest.approx(PRESHEAR_WINDOWS * shear.steady_window())
    assert shear.preshear_travel() >= 4 * shear.steady_window()
    assert shear.preshear_travel() + shear.displacement > 0.5 * config.box.narrowest()
    rendered(config)
    preshear = render_shear_script(config, shear.preshear_normal_stress, shear.seed,
                                   mode="preshear", consolidated_file="c.bin.gz",
                                   presheared_file="p.bin.gz")
    compile(preshear, "preshear.py", "exec")


def test_lab_curves_set_the_travel(tmp_path):
    lab = curves_sheet(tmp_path / "curves.csv", 25.0, 2000.0, travel=0.002)
    config, _ = written(init(tmp_path, lab, "--particles", "6000")[0])
    assert config.target.lab_curves is None  # resolved
    assert config.shear.displacement == pytest.approx(0.002)


@pytest.mark.parametrize("cell", [(), ("--cell", "circular"), ("--cell", "annular")])
def test_every_value_has_a_comment(tmp_path, cell):
    lab = line_sheet(tmp_path / "lab.csv", 25.0, 3000.0)
    lines = init(tmp_path, lab, *cell, "--particles", "8000")[0].read_text().splitlines()
    for k, line in enumerate(lines):
        if "=" in line and not line.startswith("#") and line.split()[0] not in ("min", "max"):
            assert lines[k - 1].startswith("#"), line


def test_the_cost_is_printed_and_over_hours_the_trades(tmp_path):
    lab = line_sheet(tmp_path / "lab.csv", 25.0, 3000.0)
    out, printed = init(tmp_path, lab, "--length", "0.06", "--width", "0.06", "--height",
                        "0.03", "--particles", "20000", "--hours", "0.5")
    assert "us per particle-step" in printed
    assert "over --hours 0.5" in printed and "a cluster:" in printed
    assert "fewer particles" in printed and "wider tolerances" in printed
    assert "over --hours 0.5" in out.read_text()


def test_force_overwrites(tmp_path):
    lab = line_sheet(tmp_path / "lab.csv", 25.0, 3000.0)
    out, _ = init(tmp_path, lab)
    out.write_text("old")
    init(tmp_path, lab, "--force")
    assert out.read_text().startswith("# Written by")


def test_values_are_written_safely():
    assert toml_value('a"b\\c\nd\x1b') == '"a\\"b\\\\c\\u000Ad\\u001B"'
    assert toml_value([1.0, 2]) == "[1.0, 2]"
    with pytest.raises(ValueError):
        toml_value(math.nan)
    text = render_toml(["head\nline"], {"s": [Entry("k", 'x"\n[evil]', "why\n[evil]")]})
    assert tomllib.loads(text) == {"s": {"k": 'x"\n[evil]'}}


def test_a_lab_file_name_with_quotes_is_escaped(tmp_path):
    lab = line_sheet(tmp_path / 'a "lab" \\ file.csv', 25.0, 3000.0)
    config, data = written(init(tmp_path, lab)[0])
    assert data["target"]["lab_tests"] == 'a "lab" \\ file.csv'
    assert config.target.estimate.phi_deg > 0
