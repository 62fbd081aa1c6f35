"""`yadecal init`'s cost estimate against the measured runs it was fitted to: init_cost.py's
lines at two sizes and its repeat (benchmarks/results/init_cost.json, init_cost_repeat.json,
and the README's reading of their run stores) and scaling_astm's three scenes
(benchmarks/results/scaling_astm.json). No YADE."""

from __future__ import annotations

import json
from dataclasses import replace

import pytest

from benchmarks import init_cost as benchmark
from tests.conftest import ROOT
from tests.init_sheets import jenike_sheet
from yadecal.calibration.init.init_config import Request, initialise
from yadecal.calibration.init.init_cost import (
    MEASURED_COUNTS,
    MEASURED_US,
    STEP_COST_US,
    one_test_steps,
    settle_steps,
    timestep,
    us_per_step,
)
from yadecal.config import load_config

RESULTS = ROOT / "benchmarks" / "results"
LAB = ROOT / "campaigns" / "lab_example"
# What init_cost's run stores gave per test (benchmarks/README.md, "`init_cost.py`"): a seed's
# settling, one consolidation, one shear.
SETTLE, CONSOLIDATE, SHEAR = 72_800, 14_000, 129_000


@pytest.fixture(scope="module")
def benchmark_scene(tmp_path_factory):
    """The config init_cost.py measured: lab_example's sheet and sieve, a budget of 2,000."""
    output = tmp_path_factory.mktemp("init_cost") / "init_2000.toml"
    return initialise(Request(LAB / "lab_tests.csv", LAB / "sieve.csv", "rectangular", {},
                              2000, 2, None, output, 2600.0))


def _rows() -> list[dict]:
    return [row for name in ("init_cost.json", "init_cost_repeat.json")
            for row in json.loads((RESULTS / name).read_text())["rows"]]


@pytest.mark.parametrize("row", _rows(), ids=lambda row: row["cell_mm"])
def test_the_estimate_is_the_measured_cost_of_init_cost_s_lines(tmp_path, row):
    side, height = (float(v) / 1e3 for v in row["cell_mm"].removesuffix("mm").split("x"))
    written = benchmark.write_config(side, height, 20_000, 2, tmp_path / "c.toml")
    assert written.cost.count == row["spheres"]
    assert 0.9 < row["measured_s"] / written.cost.seconds_per_test < 1.1, row


def test_its_steps_are_the_measured_steps(benchmark_scene):
    config = benchmark_scene.config
    steps = one_test_steps(config)
    stresses = len(config.shear.normal_stresses)
    assert steps.settle * stresses == pytest.approx(SETTLE, rel=0.03)  # one seed's, shared
    assert steps.consolidate == pytest.approx(CONSOLIDATE, rel=0.15)
    assert steps.shear == pytest.approx(SHEAR, rel=0.01)
    assert steps.processes == 2 + 1 / stresses  # the test, its consolidation, a shared sample


@pytest.mark.parametrize("row", json.loads((RESULTS / "scaling_astm.json").read_text())["rows"],
                         ids=lambda row: str(row["count"]))
def test_settling_follows_the_fall_in_scaling_astm_s_scenes(row):
    astm = load_config(ROOT / "campaigns" / "astm.toml")
    length, width, height = row["box_m"]
    config = replace(astm, box=replace(astm.box, length=length, width=width, height=height),
                     particles=replace(astm.particles, count=row["count"]))
    assert timestep(config) == pytest.approx(row["timestep_s"], rel=0.01)
    assert settle_steps(config) == pytest.approx(row["settle_steps"], rel=0.05)


def test_a_particle_step_costs_init_cost_s_figures_grown_as_step_cost_s_beyond():
    for count, us in zip(MEASURED_COUNTS, MEASURED_US, strict=True):
        assert us_per_step(count) == pytest.approx(us)
    assert us_per_step(440) == pytest.approx(MEASURED_US[0])  # held below
    assert MEASURED_US[0] < us_per_step(2_500) < MEASURED_US[1]
    assert us_per_step(10_000) / us_per_step(5_000) == pytest.approx(
        STEP_COST_US[2] / STEP_COST_US[1])


def test_a_jenike_test_shares_its_seed_s_consolidation_and_pre_shear(tmp_path):
    lab = jenike_sheet(tmp_path / "locus.csv", 30.0, 1500.0)
    written = initialise(Request(lab, None, "circular", {}, 8000, 2, None,
                                 tmp_path / "c.toml", 2600.0))
    config = written.config
    shear, steps = config.shear, one_test_steps(config)
    stresses = len(shear.normal_stresses)
    per_metre = 1.0 / (shear.velocity * timestep(config))
    assert steps.shear == pytest.approx(
        (shear.displacement + shear.preshear_travel() / stresses) * per_metre)
    assert steps.processes == 1 + 3 / stresses  # the test; the seed's sample, consolidation
    assert "shearing" in written.messages[0]   # and pre-shear


def test_the_benchmark_writes_a_config_per_cell_size(tmp_path):
    sizes = benchmark.cells(benchmark.CELLS)
    counts = []
    for side, height in sizes:
        path = tmp_path / f"{side}.toml"
        written = benchmark.write_config(side, height, 20_000, 2, path)
        config = load_config(path)
        assert (config.box.length, config.box.height) == (side, height)
        assert config.particles.size_scale == 1.0  # the sieve's own size: the budget is above
        counts.append(config.particles.count)
        assert written.cost.count == config.particles.count
    assert counts[:2] == list(MEASURED_COUNTS)  # the scenes measured, then larger ones
    assert len(set(counts)) == len(sizes) >= 2 and counts == sorted(counts)
