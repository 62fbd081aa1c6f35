"""A failure line with real YADE: fit, reuse, kill-and-resume, shared sample preparation."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pandas as pd
import pytest

from tests.conftest import TINY, processes_under, yadecal
from tests.output_keys import named_words

pytestmark = pytest.mark.yade


@pytest.fixture(scope="module")
def line(tmp_path_factory):
    out = tmp_path_factory.mktemp("line")
    done = yadecal("shear", str(TINY), "--out", str(out), "--jobs", "2")
    assert done.returncode == 0, done.stderr
    return out, done


def test_fit_matches_an_independent_regression(line):
    out, done = line
    tests = pd.read_csv(out / "tests.csv")
    assert len(tests) == 3 and (tests["status"] == "ok").all()
    fit = json.loads((out / "failure_line.json").read_text())
    for strength in ("peak", "residual"):
        slope, intercept = np.polyfit(
            tests["normal_stress_pa"], tests[f"{strength}_shear_stress_pa"], 1
        )
        phi = np.degrees(np.arctan(slope))
        low, high = fit[strength]["phi_ci_deg"]
        assert low <= phi <= high
        assert abs(fit[strength]["phi_deg"] - phi) < 1e-6
        low, high = fit[strength]["c_ci_pa"]
        assert low <= intercept <= high
    for name in ("failure_line.png", "curves.png"):
        assert (out / name).stat().st_size > 1000
    assert "3 run, 0 reused" in done.stdout


def test_second_identical_command_runs_no_yade(line):
    out, _ = line
    before = (out / "failure_line.json").read_text()
    again = yadecal("shear", str(TINY), "--out", str(out), "--jobs", "2")
    assert again.returncode == 0, again.stderr
    assert "0 run, 3 reused" in again.stdout
    assert (out / "failure_line.json").read_text() == before


def test_killed_run_resumes_to_the_same_failure_line(line, tmp_path):
    reference, _ = line
    out = tmp_path / "killed"
    process = subprocess.Popen(
        [sys.executable, "-m", "yadecal", "shear", str(TINY), "--out", str(out), "--jobs", "1"],
        stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
    )
    deadline = time.monotonic() + 300
    while not list(out.glob("runs/tests/*/result.json")):
        assert time.monotonic() < deadline and process.poll() is None
        time.sleep(0.5)
    time.sleep(3)  # well inside the second test
    os.kill(process.pid, signal.SIGKILL)
    process.wait()
    time.sleep(1)
    assert processes_under(out) == [], "YADE outlived the killed yadecal"
    finished = {p.parent.name for p in out.glob("runs/tests/*/result.json")}
    assert 1 <= len(finished) < 3
    resumed = yadecal("shear", str(TINY), "--out", str(out), "--jobs", "2")
    assert resumed.returncode == 0, resumed.stderr
    assert f"{3 - len(finished)} run, {len(finished)} reused" in resumed.stdout
    assert json.loads((out / "failure_line.json").read_text()) == json.loads(
        (reference / "failure_line.json").read_text()
    )


def test_shared_preparation_matches_own_preparation(line, tmp_path):
    reference, _ = line
    own = yadecal(
        "shear", str(TINY), "--out", str(tmp_path / "own"), "--jobs", "2", "--own-samples"
    )
    assert own.returncode == 0, own.stderr
    shared = pd.read_csv(reference / "tests.csv").set_index("normal_stress_pa")
    alone = pd.read_csv(tmp_path / "own" / "tests.csv").set_index("normal_stress_pa")
    assert not (tmp_path / "own" / "runs" / "samples").exists()
    difference = (shared["peak_shear_stress_pa"] - alone["peak_shear_stress_pa"]).abs()
    # The repeat-to-repeat spread of this scene is several kPa; same-seed preparations
    # start from identical spheres, so they must agree far more closely than that.
    assert (difference < 0.02 * shared["peak_shear_stress_pa"]).all(), difference


def test_every_output_key_of_a_real_line_is_in_docs_outputs_md(line):
    """docs/outputs.md cannot drift from what a run writes: every key of a real test's
    result.json and of the line's failure_line.json is named there."""
    out, _ = line
    documented = named_words()
    result = json.loads(next(out.glob("runs/tests/*/result.json")).read_text())
    summary = json.loads((out / "failure_line.json").read_text())
    keys = set(result) | set(summary) | {key for value in summary.values()
                                         if isinstance(value, dict) and "phi_deg" in value
                                         for key in value}
    missing = sorted(key for key in keys if key not in documented
                     and not key.startswith(("material.", "walls.")))
    assert not missing, f"keys of a real run that docs/outputs.md does not name: {missing}"
