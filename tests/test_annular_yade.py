"""The annular cell in real YADE (campaigns/tiny_annular.toml: 480 spheres in a ring shear
tester's trough, its lid held by its torque): nothing escapes, no wall contact is doubled,
the servo holds, tau is the formula on the logged torque, one sample per seed gives a yield
locus from a steady pre-shear, a calibration runs on it and its material card loads in a
fresh scene."""

from __future__ import annotations

import json
import math
import tomllib

import pytest

from tests.conftest import ROOT, yadecal_ok
from tests.test_circular_yade import calibration_card_loads, results
from yadecal.testing.config_files import write_toml

pytestmark = pytest.mark.yade


def annular_data() -> dict:
    return tomllib.loads((ROOT / "campaigns" / "tiny_annular.toml").read_text())


@pytest.fixture(scope="module")
def line(tmp_path_factory):
    root = tmp_path_factory.mktemp("annular")
    config = write_toml(root / "annular.toml", annular_data())
    out = root / "out"
    yadecal_ok("shear", config, "--out", out, "--jobs", "2")
    return out


@pytest.fixture(scope="module")
def locus(tmp_path_factory):
    root = tmp_path_factory.mktemp("annular_ring")
    data = annular_data()
    data["material"] |= {"normal_cohesion": 1e5, "shear_cohesion": 1e5}
    data["shear"] |= {"procedure": "jenike", "preshear_normal_stress": 30e3,
                      "normal_stresses": [10e3, 20e3], "preshear_displacement": 0.03,
                      "preshear_window": 0.005, "preshear_tolerance": 0.25}
    config = write_toml(root / "ring.toml", data)
    out = root / "out"
    yadecal_ok("shear", config, "--out", out, "--jobs", "2")
    return out


def test_nothing_escapes_no_wall_contact_is_doubled_and_the_servo_holds(line, locus):
    tests = results(line) + results(locus)
    assert len(tests) == 3 + 2
    for result, _ in tests:
        assert result["status"] == "ok", result
        assert result["n_escaped"] == 0
        assert result["duplicate_wall_contacts"] == [0] * len(result["duplicate_wall_contacts"])
        measured = result["measured_normal_stress_pa"]
        assert abs(measured - result["normal_stress_pa"]) <= 0.01 * result["normal_stress_pa"]
        assert result["servo_max_rel_error"] < 0.05
        assert result["n_particles"] == 480


def test_tau_is_the_formula_on_the_logged_torque_and_the_trough_turned(line, locus):
    box = annular_data()["box"]
    r_o, r_i = 0.5 * box["outer_diameter"], 0.5 * box["inner_diameter"]
    r_mean = 0.5 * (r_o + r_i)
    for result, log in results(line) + results(locus):
        formula = 3.0 * log["lid_torque_nm"] / (2.0 * math.pi * (r_o**3 - r_i**3))
        assert log["shear_stress_pa"].to_numpy() == pytest.approx(formula.to_numpy(),
                                                                   rel=1e-9, abs=1e-9)
        # the trough turned the logged travel along the mean circumference, and the lid
        # resisted it: a positive torque once the shear has begun
        assert log["shear_displacement_m"].to_numpy() == pytest.approx(
            (r_mean * log["trough_angle_rad"]).to_numpy(), rel=1e-9, abs=1e-12)
        assert log["lid_torque_nm"].iloc[len(log) // 2:].mean() > 0.0
        assert result["nominal_area_m2"] == pytest.approx(math.pi * (r_o**2 - r_i**2),
                                                          rel=1e-12)


def test_a_failure_line_comes_out(line):
    fit = json.loads((line / "failure_line.json").read_text())["peak"]
    assert 0.0 < fit["phi_deg"] < 60.0 and math.isfinite(fit["c_pa"])
    assert (line / "curves.png").stat().st_size > 10_000


def test_one_sample_gives_a_yield_locus_from_a_steady_preshear(locus):
    found = json.loads((locus / "yield_locus.json").read_text())
    assert found["n_seeds"] == 1 and found["n_points"] == 2
    assert found["sigma_1_pa"] > found["sigma_c_pa"] > 0.0
    assert found["ffc"] > 1.0
    for result, _ in results(locus):
        preshear = result["phases"]["preshear"]
        assert preshear["steady_change"] <= preshear["tolerance"]
    assert (locus / "procedure_curves.png").stat().st_size > 10_000


def test_a_calibration_runs_on_it_and_its_card_loads_in_a_fresh_scene(tmp_path):
    calibration_card_loads(tmp_path, annular_data())
