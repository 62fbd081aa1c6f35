"""One shear test with real YADE on the tiny scene: servo, containment, repeatability, physics."""

from __future__ import annotations

import math

import pytest

from tests.conftest import tiny_config
from yadecal.sim.executors import LocalExecutor
from yadecal.sim.progress import Progress
from yadecal.sim.runner import ShearTest, run_test
from yadecal.sim.store import RunStore

pytestmark = pytest.mark.yade

SIGMA = 20e3


@pytest.fixture(scope="module")
def results(tmp_path_factory):
    """Five tests in one parallel batch; "again" repeats "base" in a store of its own."""
    base = tiny_config()
    cases = {
        "base": (base, "a"),
        "again": (base, "b"),
        "smooth": (tiny_config(material={"friction_deg": 10.0}), "a"),
        "slippery": (tiny_config(material={"friction_deg": 3.0}), "a"),
        "bonded": (tiny_config(material={"normal_cohesion": 5e5, "shear_cohesion": 5e5}), "a"),
    }
    root = tmp_path_factory.mktemp("shear")
    items = [(name, ShearTest(config, SIGMA, seed=1), RunStore(root / store))
             for name, (config, store) in cases.items()]
    records = LocalExecutor(2).map(
        lambda item, on_start: run_test(item[1], item[2], on_start), items, Progress(len(items))
    )
    return {name: record for (name, _, _), record in zip(items, records, strict=True)}


@pytest.mark.parametrize("name", ["base", "again", "smooth", "slippery", "bonded"])
def test_servo_holds_normal_stress_and_nothing_escapes(results, name):
    result = results[name].result
    assert result["status"] == "ok", result
    assert result["servo_max_rel_error"] < 0.05
    assert abs(result["measured_normal_stress_pa"] - SIGMA) / SIGMA < 0.02
    assert result["n_escaped"] == 0
    assert result["n_particles"] == tiny_config().particles.count


def test_bulk_density_is_that_of_a_packing_of_spheres(results):
    """Spheres of the particle density (2600 kg/m3) pack to a solid fraction of about 0.55 to
    0.65 in a box; the dilation to the peak lowers the density a little, never by a tenth."""
    for name in ("base", "smooth", "bonded"):
        result = results[name].result
        density = result["bulk_density_kg_m3"]
        assert 0.5 * 2600 < density < 0.7 * 2600, (name, density)
        assert 0.9 * density < result["bulk_density_at_peak_kg_m3"] <= 1.02 * density, name
        assert result["sample_mass_kg"] > 0


def test_same_config_and_seed_give_the_same_peak(results):
    first, second = results["base"], results["again"]
    assert first.run_dir != second.run_dir
    assert not first.reused and not second.reused
    assert first.result["peak_shear_stress_pa"] == second.result["peak_shear_stress_pa"]


def test_higher_friction_gives_higher_peak(results):
    """25 against 3 deg: one 440-sphere sample's peak scatters by about 10% (measured over
    4 seeds), so 25 against 10 deg (about 20% apart) can change order by chance; spheres
    without rolling resistance saturate above about 30 deg."""
    assert (results["base"].result["peak_shear_stress_pa"]
            > results["slippery"].result["peak_shear_stress_pa"] * 1.2)


def test_cohesion_gives_higher_peak(results):
    assert (results["bonded"].result["peak_shear_stress_pa"]
            > results["base"].result["peak_shear_stress_pa"] * 1.1)


def test_strength_ratio_is_plausible_for_the_friction(results):
    """Sphere packings at 10-25 deg contact friction mobilise about 18-32 deg at peak."""
    for name in ("base", "smooth"):
        result = results[name].result
        mobilised = math.degrees(math.atan(result["peak_shear_stress_pa"] / SIGMA))
        assert 15.0 < mobilised < 35.0, (name, mobilised)
    assert results["base"].result["inertial_number"] < 5e-3
