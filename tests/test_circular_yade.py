"""The circular cell in real YADE (campaigns/tiny_circular.toml: 440 spheres, a 20.7 mm cell
sheared from a 1 mm offset): nothing escapes, no wall contact is doubled, the servo holds,
the logged sheared area is the lens of the two circles, a failure line and a Jenike yield
locus come out, a calibration runs on it and its material card loads in a fresh scene."""

from __future__ import annotations

import json
import math
import tomllib

import pandas as pd
import pytest

from tests.conftest import ROOT, yadecal_ok
from tests.test_card_yade import MATERIAL_ATTRIBUTES, SCENE
from yadecal.sim.cells.circular import lens_area
from yadecal.sim.engine import find_engine, run_script
from yadecal.testing.config_files import write_toml

pytestmark = pytest.mark.yade

RADIUS = 0.5 * 0.0207
OFFSET = 0.001


def circular_data() -> dict:
    return tomllib.loads((ROOT / "campaigns" / "tiny_circular.toml").read_text())


def results(out) -> list[tuple[dict, pd.DataFrame]]:
    """Every shear test's result.json and force log under out/runs/tests."""
    found = []
    for path in sorted((out / "runs" / "tests").glob("*/result.json")):
        log = path.parent / "force_log.csv"
        if log.exists():
            found.append((json.loads(path.read_text()), pd.read_csv(log)))
    return found


@pytest.fixture(scope="module")
def line(tmp_path_factory):
    root = tmp_path_factory.mktemp("circular")
    config = write_toml(root / "circular.toml", circular_data())
    out = root / "out"
    yadecal_ok("shear", config, "--out", out, "--jobs", "2")
    return out


@pytest.fixture(scope="module")
def locus(tmp_path_factory):
    root = tmp_path_factory.mktemp("circular_jenike")
    data = circular_data()
    data["material"] |= {"normal_cohesion": 1e5, "shear_cohesion": 1e5}
    data["shear"] |= {"procedure": "jenike", "preshear_normal_stress": 40e3,
                      "normal_stresses": [10e3, 25e3], "repeats": 2,
                      "preshear_displacement": 0.004, "preshear_window": 0.0008,
                      "preshear_tolerance": 0.25}
    config = write_toml(root / "jenike.toml", data)
    out = root / "out"
    yadecal_ok("shear", config, "--out", out, "--jobs", "2")
    return out


def test_nothing_escapes_no_wall_contact_is_doubled_and_the_servo_holds(line, locus):
    tests = results(line) + results(locus)
    assert len(tests) == 3 + 4
    for result, _ in tests:
        assert result["status"] == "ok", result
        assert result["n_escaped"] == 0
        assert result["duplicate_wall_contacts"] == [0] * len(result["duplicate_wall_contacts"])
        # the mean over the shear within 1%, every interval within 5% (as the box's)
        measured = result["measured_normal_stress_pa"]
        assert abs(measured - result["normal_stress_pa"]) <= 0.01 * result["normal_stress_pa"]
        assert result["servo_max_rel_error"] < 0.05
        assert result["n_particles"] == 440


def test_the_logged_sheared_area_is_the_lens_of_the_two_circles(line, locus):
    for result, log in results(line) + results(locus):
        prior = result["phases"].get("preshear", {}).get("upper_shift_m", 0.0)
        for shift, area in zip(log["shear_displacement_m"], log["shear_plane_area_m2"],
                               strict=True):
            assert area == pytest.approx(lens_area(RADIUS, shift + prior - OFFSET), rel=1e-9)
        assert result["nominal_area_m2"] == pytest.approx(math.pi * RADIUS**2, rel=1e-12)


def test_a_failure_line_comes_out(line):
    fit = json.loads((line / "failure_line.json").read_text())["peak"]
    assert 0.0 < fit["phi_deg"] < 60.0 and math.isfinite(fit["c_pa"])
    assert (line / "failure_line.png").stat().st_size > 10_000


def test_a_jenike_yield_locus_comes_out(locus):
    found = json.loads((locus / "yield_locus.json").read_text())
    assert found["sigma_1_pa"] > found["sigma_c_pa"] > 0.0
    assert found["ffc"] > 1.0


def test_a_calibration_runs_on_it_and_its_card_loads_in_a_fresh_scene(tmp_path):
    calibration_card_loads(tmp_path, circular_data())


def calibration_card_loads(tmp_path, data: dict) -> None:
    """A cell's scene calibrated in cohesion alone, its target the line at its start (the run
    measures and ends there): CONVERGED, and its material.py loads in a fresh YADE scene."""
    data["shear"]["normal_stresses"] = [10e3, 20e3, 30e3, 40e3]
    data["material"] |= {"normal_cohesion": 1e5, "shear_cohesion": 1e5}
    data["target"] = {"phi_deg": 30.0, "c_pa": 2000.0, "phi_tol_deg": 15.0, "c_tol_pa": 6000.0}
    data["calibration"] = {"method": "joint", "max_simulations": 24,
                           "parameters": {"cohesion": {"start": 1e5, "min": 0.0, "max": 1e6}}}
    config = write_toml(tmp_path / "calibrate.toml", data)
    out = tmp_path / "out"
    done = yadecal_ok("calibrate", config, "--out", out, "-j", "2")
    report = json.loads((out / "calibration.json").read_text())
    assert report["status"] == "CONVERGED", done.stdout
    assert report["n_simulations"] <= 24
    scene = tmp_path / "scene"
    scene.mkdir()
    script = scene / "scene.py"
    script.write_text(SCENE.format(card_dir=str(out), attributes=MATERIAL_ATTRIBUTES))
    run = run_script(find_engine("yade"), script, 1, 300.0)
    assert run.exit_code == 0, (scene / "stderr.txt").read_text()[-3000:]
    found = json.loads((scene / "found.json").read_text())
    card = json.loads((out / "material.json").read_text())
    particle = card["yade"]["particle_material"]
    assert found["particle"] == {a: particle[a] for a in MATERIAL_ATTRIBUTES}
    assert found["particle"]["normalCohesion"] == report["parameters"]["cohesion"]
