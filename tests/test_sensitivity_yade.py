"""`yadecal sensitivity` on the real tiny cohesive scene (the quickstart's, 4 tests a line)."""

from __future__ import annotations

import json
import tomllib

import pytest

from tests.conftest import ROOT, yadecal
from yadecal.testing.config_files import write_toml

pytestmark = pytest.mark.yade


def test_sensitivity_measures_cohesion_moving_c_and_reports_every_value(tmp_path):
    data = tomllib.loads((ROOT / "campaigns" / "quickstart.toml").read_text())
    # Each parameter starts at its lower bound: 2 lines at the start and 1 per parameter.
    data["calibration"]["parameters"] = {
        "friction_deg": {"start": 20.0, "min": 20.0, "max": 35.0},
        "cohesion": {"start": 0.0, "min": 0.0, "max": 3e5}}
    config = write_toml(tmp_path / "sensitivity.toml", data)
    out = tmp_path / "out"
    done = yadecal("sensitivity", config, "--out", out, "--jobs", "2")
    assert done.returncode == 0, done.stdout + done.stderr
    report = json.loads((out / "sensitivity.json").read_text())
    assert set(report["effects"]) == {"friction_deg", "cohesion"}
    values = set(report["units"])
    assert {"phi_deg", "c_pa", "bulk_density_kg_m3"} <= values
    # bonds form after consolidation: cohesion cannot change the density it is read from
    density = report["effects"]["cohesion"]["bulk_density_kg_m3"]
    assert not density["significant"], density
    assert report["density_noise_per_test_kg_m3"] > 0
    for effects in report["effects"].values():
        assert set(effects) == values
    cohesion = report["effects"]["cohesion"]["c_pa"]
    assert cohesion["estimate"] > 2 * cohesion["se"] > 0, cohesion
    assert cohesion["per_tolerance"] == pytest.approx(cohesion["estimate"] / 1500.0)
    assert report["tests"] == 16 and report["lines"] == 4
    assert "cohesion" in report["recommendation"]["move"]
    assert (out / "sensitivity.png").stat().st_size > 1000
    assert "move: " in done.stdout and "friction_deg" in done.stdout
    # The study's lines are the plan's: --plan into the same directory runs no test.
    plan = yadecal("calibrate", config, "--plan", "--out", out, "--jobs", "2")
    assert plan.returncode in (0, 6), plan.stdout + plan.stderr  # 6: the target out of reach
    assert len(list(out.glob("runs/tests/*/result.json"))) == 16
