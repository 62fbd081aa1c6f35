"""A real calibration on the tiny scene: simulate a known parameter set, then find it back.

The scene is the quickstart's (440 spheres, 4 normal stresses, 1 repeat). Its failure
line responds to cohesion strongly and smoothly enough (c by about 35 Pa per kPa of bond
cohesion) to calibrate against the line's noise; its response to friction is inside that
noise (see the README), so the test calibrates cohesion with friction fixed.
"""

from __future__ import annotations

import json
import subprocess
import sys
import tomllib

import pytest

from tests.conftest import ROOT
from tests.output_keys import assert_documented
from yadecal.calibration.run import YadeEvaluator
from yadecal.config import parse_config
from yadecal.sim.executors import LocalExecutor
from yadecal.sim.store import RunStore
from yadecal.testing.config_files import write_toml

pytestmark = pytest.mark.yade

TRUTH = {"cohesion": 1.5e5}


def cohesion_problem() -> dict:
    """The quickstart scene at friction 25 deg, calibrating cohesion alone from 3e5 Pa."""
    data = tomllib.loads((ROOT / "campaigns" / "quickstart.toml").read_text())
    data["material"]["friction_deg"] = 25.0
    data["calibration"]["parameters"] = {"cohesion": {"start": 3e5, "min": 0.0, "max": 1e6}}
    data["target"] |= {"phi_tol_deg": 5.0, "c_tol_pa": 1500.0}
    return data


def calibrate_to_truth(tmp_path, data: dict, truth_store, more_targets=None):
    """Simulate the line at TRUTH, make it the target (with more_targets(truth)'s keys, if
    given), run `yadecal calibrate` into tmp_path/out and check it converged to it; returns the
    report, the command and the truth."""
    config = parse_config(data, "quickstart.toml")
    truth = YadeEvaluator(config, RunStore(truth_store), LocalExecutor(2))([TRUTH])[0]
    assert truth.line.n_failed == 0
    data["target"] |= {"phi_deg": truth.phi_deg, "c_pa": truth.c_pa}
    data["target"] |= more_targets(truth) if more_targets else {}
    path = write_toml(tmp_path / "calibrate.toml", data)
    out = tmp_path / "out"
    done = subprocess.run(
        [sys.executable, "-m", "yadecal", "calibrate", str(path), "--out", str(out), "-j", "2"],
        capture_output=True, text=True,
    )
    assert done.returncode == 0, done.stdout + done.stderr
    report = json.loads((out / "calibration.json").read_text())
    assert_documented(report, "calibration.json")  # docs/outputs.md lists exactly its keys
    assert report["status"] == "CONVERGED"
    assert abs(report["phi_deg"] - truth.phi_deg) <= data["target"]["phi_tol_deg"]
    assert abs(report["c_pa"] - truth.c_pa) <= data["target"]["c_tol_pa"]
    assert report["parameters"]["cohesion"] != 3e5
    return report, done, truth


def test_calibration_reaches_a_simulated_target(tmp_path):
    data = cohesion_problem()
    report, done, truth = calibrate_to_truth(tmp_path, data, tmp_path / "truth")
    out = tmp_path / "out"
    assert report["n_simulations"] <= data["calibration"]["max_simulations"]
    final = json.loads((out / "final" / "failure_line.json").read_text())["peak"]
    assert final["phi_deg"] == pytest.approx(report["final_failure_line"]["phi_deg"])
    # the reported phi and c are the local model's over every test near the calibrated point
    assert abs(report["phi_deg"] - final["phi_deg"]) <= 3 * final["phi_se_deg"] + 1e-9
    # the interval is of the cohesion matching the target exactly, not of the calibrated value
    low, high = report["identification"]["parameters"]["cohesion"]["interval"]
    assert 0.0 <= low < high <= 1e6
    assert report["model"]["n_tests"] == report["n_simulations"] - report["model"]["n_failed"]
    for name in ("convergence.png", "iterations.csv", "final/failure_line.png", "material.py",
                 "material.json", "report.md", "report.png"):
        assert (out / name).stat().st_size > 100
    card = json.loads((out / "material.json").read_text())
    assert card["material"]["normal_cohesion"] == report["parameters"]["cohesion"]
    assert report["core_hours"] > 0
    assert "CONVERGED" in done.stdout
    assert "nan" not in done.stdout and "95% interval" in done.stdout
    # a target without standard errors: the summary says what its intervals leave out
    assert "the target has no standard errors" in done.stdout
