"""Campaigns with real YADE: a grid and a one-at-a-time study, reuse, kill-and-resume, status.

The scene is the tiny one with 3 normal stresses (a failure line needs 3 tests), 1 repeat,
10 log rows and half the travel, so a test takes about 10 s of one core.
"""

from __future__ import annotations

import os
import random
import signal
import subprocess
import sys
import time
from pathlib import Path

import pandas as pd
import pytest

from tests.conftest import tiny_data, yadecal, yadecal_ok

pytestmark = pytest.mark.yade


def quick_base() -> dict:
    base = tiny_data()
    base["shear"] |= {"normal_stresses": [10e3, 20e3, 30e3], "repeats": 1, "log_points": 10,
                      "displacement": 0.001}
    return base


def write_campaign(
    path: Path, design_kind: str, table: str, values: dict, extra: str = ""
) -> Path:
    """A campaign file with the quick base inline as [base.*] tables; `extra` is appended."""
    lines = []
    for section, keys in quick_base().items():
        lines.append(f"[base.{section}]")
        lines += [f"{key} = {value!r}" for key, value in keys.items()]
    lines += ["[design]", f'kind = "{design_kind}"', f"[design.{table}]"]
    lines += [f'"{key}" = {levels!r}' for key, levels in values.items()]
    path.write_text("\n".join(lines) + "\n" + extra)
    return path


@pytest.fixture(scope="module")
def grid(tmp_path_factory):
    """Two points that differ only in cohesion, so they share their prepared samples."""
    directory = tmp_path_factory.mktemp("grid")
    file = write_campaign(directory / "grid.campaign.toml", "grid", "values",
                          {"material.cohesion": [0, 20000]})
    out = directory / "out"
    return file, out, yadecal_ok("campaign", file, "--out", out, "--jobs", "2")


def test_grid_campaign_writes_a_row_per_point_and_per_test(grid):
    _, out, done = grid
    assert "2 design points, 6 YADE tests, 0 already in the store" in done.stdout
    assert "6 tests: 6 run, 0 reused, 0 failed" in done.stdout
    points = pd.read_csv(out / "points.csv")
    assert list(points["point"]) == [0, 1]
    assert list(points["material.cohesion"]) == [0, 20000]
    assert (points["n_tests"] == 3).all() and (points["n_failed"] == 0).all()
    for strength in ("peak", "residual"):
        phi = points[f"{strength}_phi_deg"]
        assert phi.between(5, 60).all()
        assert (points[f"{strength}_phi_ci_low_deg"] <= phi).all()
        assert (phi <= points[f"{strength}_phi_ci_high_deg"]).all()
    tests = pd.read_csv(out / "tests.csv")
    assert len(tests) == 6 and list(tests.columns[:2]) == ["point", "normal_stress_pa"]
    assert sorted(tests.groupby("point")["normal_stress_pa"].apply(list).sum()) == sorted(
        [10e3, 20e3, 30e3] * 2)
    assert (tests.loc[tests["point"] == 1, "material.normal_cohesion"] == 20000).all()
    assert len(list(out.glob("runs/samples/*/result.json"))) == 1  # cohesion comes later
    assert (out / "parameters.png").stat().st_size > 10_000
    assert (out / "campaign.json").exists()


def test_grid_campaign_again_runs_no_yade(grid):
    file, out, _ = grid
    before = (out / "points.csv").read_text()
    again = yadecal("campaign", str(file), "--out", str(out), "--jobs", "2")
    assert again.returncode == 0, again.stderr
    assert "6 YADE tests, 6 already in the store" in again.stdout
    assert "6 tests: 0 run, 6 reused, 0 failed" in again.stdout
    assert (out / "points.csv").read_text() == before
    shown = yadecal("status", str(out))
    assert "finished 6 (6 ok, 0 failed), running 0, pending 0" in shown.stdout


def test_dry_run_renders_every_script_and_runs_nothing(grid, tmp_path):
    file, _, _ = grid
    dry = yadecal("campaign", str(file), "--out", str(tmp_path), "--dry-run")
    assert dry.returncode == 0, dry.stderr
    assert "6 scripts" in dry.stdout and "nothing ran" in dry.stdout
    assert len(list(tmp_path.glob("dry-run/p00[01]/sigma*Pa-seed1.py"))) == 6
    assert not (tmp_path / "runs" / "tests").exists()


@pytest.fixture(scope="module")
def interrupted(tmp_path_factory):
    """A one-at-a-time campaign killed at a random moment after its first finished test
    (the delay is printed, to replay a failure), then resumed."""
    directory = tmp_path_factory.mktemp("oat")
    file = write_campaign(directory / "oat.campaign.toml", "one_at_a_time", "levels",
                          {"material.friction_deg": [25, 35]})  # 25 is the base: 2 points
    out = directory / "out"
    process = subprocess.Popen(
        [sys.executable, "-m", "yadecal", "campaign", str(file), "--out", str(out),
         "--jobs", "1"],
        stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
    )
    deadline = time.monotonic() + 300
    while not list(out.glob("runs/tests/*/result.json")):
        assert time.monotonic() < deadline and process.poll() is None
        time.sleep(0.2)
    delay = random.Random().uniform(0.0, 8.0)
    print(f"killing the campaign {delay:.2f} s after its first finished test")
    time.sleep(delay)
    os.kill(process.pid, signal.SIGKILL)
    process.wait()
    finished = {p: p.stat().st_mtime_ns for p in out.glob("runs/tests/*/result.json")}
    status = yadecal("status", str(out))
    resumed = yadecal("campaign", str(file), "--out", str(out), "--jobs", "2")
    assert resumed.returncode == 0, resumed.stderr
    return out, finished, status, resumed


def test_one_at_a_time_campaign_completes_with_its_points(interrupted):
    out, _, _, resumed = interrupted
    assert "2 design points, 6 YADE tests" in resumed.stdout
    points = pd.read_csv(out / "points.csv")
    assert list(points["material.friction_deg"]) == [25, 35]
    assert list(points["moved"].fillna("")) == ["", "material.friction_deg"]
    assert points["peak_phi_deg"].notna().all() and (points["n_failed"] == 0).all()
    tests = pd.read_csv(out / "tests.csv")
    assert sorted(tests["point"]) == [0, 0, 0, 1, 1, 1]
    assert set(tests.loc[tests["point"] == 1, "material.friction_deg"]) == {35}


def test_killed_campaign_resumes_without_running_a_finished_test_again(interrupted):
    out, finished, status, resumed = interrupted
    assert 1 <= len(finished) < 6
    assert f"{len(finished)} already in the store" in resumed.stdout
    assert f"6 tests: {6 - len(finished)} run, {len(finished)} reused" in resumed.stdout
    assert {p: p.stat().st_mtime_ns for p in finished} == finished
    assert f"finished {len(finished)} ({len(finished)} ok, 0 failed), running 0, " in status.stdout
    assert f"pending {6 - len(finished)}" in status.stdout
