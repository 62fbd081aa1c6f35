"""A real calibration on the tiny scene: simulate a known parameter set, then find it back."""

from __future__ import annotations

import json
import subprocess
import sys
import tomllib

import pytest

from tests.conftest import ROOT, write_toml
from yadecal.calibration_run import YadeEvaluator
from yadecal.config import parse_config
from yadecal.executors import LocalExecutor
from yadecal.store import RunStore

pytestmark = pytest.mark.yade

TRUTH = {"friction_deg": 30.0, "cohesion": 1e5}


def test_calibration_reaches_a_simulated_target(tmp_path):
    data = tomllib.loads((ROOT / "campaigns" / "quickstart.toml").read_text())
    config = parse_config(data, "quickstart.toml")
    truth = YadeEvaluator(config, RunStore(tmp_path / "truth"), LocalExecutor(2))([TRUTH])[0]
    assert truth.line.n_failed == 0
    data["target"] |= {"phi_deg": truth.phi_deg, "c_pa": truth.c_pa}
    path = write_toml(tmp_path / "calibrate.toml", data)
    out = tmp_path / "out"
    done = subprocess.run(
        [sys.executable, "-m", "yadecal", "calibrate", str(path), "--out", str(out), "-j", "2"],
        capture_output=True, text=True,
    )
    assert done.returncode == 0, done.stdout + done.stderr
    report = json.loads((out / "calibration.json").read_text())
    assert report["status"] == "CONVERGED"
    assert abs(report["phi_deg"] - truth.phi_deg) <= data["target"]["phi_tol_deg"]
    assert abs(report["c_pa"] - truth.c_pa) <= data["target"]["c_tol_pa"]
    assert report["n_simulations"] <= data["calibration"]["max_simulations"]
    final = json.loads((out / "final" / "failure_line.json").read_text())["peak"]
    assert final["phi_deg"] == pytest.approx(report["phi_deg"])
    for name in ("convergence.png", "iterations.csv", "final/failure_line.png"):
        assert (out / name).stat().st_size > 100
    assert "converged" in done.stdout
