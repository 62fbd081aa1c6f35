"""`calibrate --plan` against a target smooth spheres cannot give, with real YADE on the tiny
scene: exit 6 and an `unreachable:` line naming the parameter to add, before any
calibration test (only the pilot's and the bound's lines are measured)."""

from __future__ import annotations

import json

import pytest

from tests.conftest import tiny_data, yadecal
from yadecal.testing.config_files import write_toml

pytestmark = pytest.mark.yade


def test_plan_refuses_a_phi_of_60_deg_from_friction_up_to_45(tmp_path):
    data = tiny_data()
    data["shear"]["stop_after_peak"] = True  # a peak target: nothing after the peak counts
    data["material"]["friction_deg"] = 10.0
    data["target"] = {"phi_deg": 60.0, "c_pa": 0.0, "phi_tol_deg": 2.0, "c_tol_pa": 1000.0}
    # start at the lower bound: one line at the upper bound is the reach's whole cost
    data["calibration"] = {"parameters": {"friction_deg": {"start": 10.0, "min": 10.0,
                                                           "max": 45.0}}}
    config = write_toml(tmp_path / "steep.toml", data)
    out = tmp_path / "out"
    done = yadecal("calibrate", "--plan", config, "--out", out, "--jobs", "2")
    assert done.returncode == 6, done.stdout + done.stderr
    lines = done.stdout.splitlines()
    cost = next(i for i, line in enumerate(lines) if line.startswith("reach: 1 lines"))
    verdicts = [line for line in lines if line.startswith("unreachable:")]
    assert len(verdicts) == 1 and lines.index(verdicts[0]) > cost, done.stdout
    assert "phi 60.0 deg is above what friction_deg up to 45 gives" in verdicts[0]
    assert "material.rolling_eta" in verdicts[0]
    reach = json.loads((out / "reach.json").read_text())
    phi = reach["values"][0]
    assert phi["name"] == "phi" and phi["high"] > phi["start"]  # friction raised phi
    assert phi["high"] + 2 * phi["high_se"] < 58.0
    # No calibration ran: the journal holds the header, the 2 pilot lines and the bound's.
    records = (out / "journal.jsonl").read_text().splitlines()
    assert len(records) == 1 + 2 + 1
    assert not (out / "calibration.json").exists()
