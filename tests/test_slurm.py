"""Real YADE through a real Slurm: a single-node Slurm on localhost (tests/local_slurm.py)
runs the Dask workers as batch jobs, and the tests cancel them, let them reach their
walltime, and compare what comes out with the same line run on the local pool."""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
import time
from pathlib import Path

import pytest

from tests.conftest import processes_under, tiny_data, yadecal
from tests.local_slurm import LocalSlurm, missing
from yadecal.testing.config_files import write_toml

pytestmark = [pytest.mark.slurm, pytest.mark.yade]
pytest.importorskip("dask_jobqueue")

WAIT_S = 600.0


@pytest.fixture(scope="module")
def slurm(tmp_path_factory):
    reason = missing()
    if reason:
        pytest.skip(reason)
    cluster = LocalSlurm(tmp_path_factory.mktemp("slurm")).start()
    saved = os.environ.get("SLURM_CONF")
    os.environ["SLURM_CONF"] = str(cluster.conf)
    yield cluster
    cluster.stop()
    if saved is None:
        os.environ.pop("SLURM_CONF")
    else:
        os.environ["SLURM_CONF"] = saved


def slurm_config(path: Path, walltime: str = "00:10:00", timeout_s: float = 300.0,
                 **shear) -> Path:
    data = tiny_data()
    data["shear"].update(shear)
    data["yade"] = {"timeout_s": timeout_s}  # a test must fit in a worker's life
    data["executor"] = {"kind": "dask", "jobs": 2, "jobqueue": {
        "kind": "slurm", "cores": 1, "memory": "1GB", "walltime": walltime,
        "log_directory": str(path.parent / "slurm-logs")}}
    return write_toml(path, data)


def local_config(path: Path, **shear) -> Path:
    data = tiny_data()
    data["shear"].update(shear)
    return write_toml(path, data)


def job_ids(slurm: LocalSlurm) -> set[str]:
    return {job for job, _ in slurm.jobs()}


def start(*args) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", "yadecal", *map(str, args)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def job_running_yade(out: Path) -> str | None:
    """The Slurm job of a YADE process running in a run directory under `out`."""
    for pid in processes_under(out):
        try:
            environment = Path(f"/proc/{pid}/environ").read_bytes().split(b"\0")
        except OSError:
            continue
        for entry in environment:
            if entry.startswith(b"SLURM_JOB_ID="):
                return entry.split(b"=", 1)[1].decode()
    return None


def wait_for(condition, what: str, timeout: float = WAIT_S):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        found = condition()
        if found:
            return found
        time.sleep(0.5)
    raise AssertionError(f"timed out waiting for {what}")


def finish(process: subprocess.Popen) -> tuple[int, str, str]:
    stdout, stderr = process.communicate(timeout=WAIT_S)
    return process.returncode, stdout, stderr


def line_values(out: Path) -> dict:
    """What a failure line measured, without where and how long it ran."""
    line = json.loads((out / "failure_line.json").read_text())
    return {strength: {key: value for key, value in fit.items() if "wall" not in key}
            for strength, fit in line.items() if isinstance(fit, dict)}


def stored_tests(out: Path) -> list[Path]:
    return sorted(out.glob("runs/tests/*/result.json"))


def test_a_cancelled_worker_job_is_replaced_and_the_line_is_the_local_one(slurm, tmp_path):
    before = job_ids(slurm)
    out = tmp_path / "slurm"
    process = start("shear", slurm_config(tmp_path / "slurm.toml"), "--out", out)
    victim = wait_for(lambda: job_running_yade(out), "a worker job to run YADE")
    status = yadecal("status", out)
    assert status.returncode == 0, status.stderr
    counted = re.search(r"^worker jobs \(slurm, named yadecal-\w+\): (\d) running, (\d) queued \(",
                        status.stdout, re.M)
    assert counted and int(counted[1]) >= 1 and int(counted[1]) + int(counted[2]) == 2, (
        status.stdout)  # the second job may still be starting
    slurm.run("scancel", victim)
    code, stdout, stderr = finish(process)
    assert code == 0, stderr
    local = yadecal("shear", local_config(tmp_path / "local.toml"), "--out", tmp_path / "local",
                    "--jobs", "2")
    assert local.returncode == 0, local.stderr
    assert line_values(out) == line_values(tmp_path / "local")
    assert len(stored_tests(out)) == 3  # the cancelled test ran again, into the same entry
    states = dict(slurm.jobs())
    used = job_ids(slurm) - before
    assert states[victim] == "CANCELLED"
    assert len(used) >= 3, f"the cancelled job was not replaced: {sorted(used)}"


def test_worker_jobs_past_their_walltime_are_replaced_and_the_command_finishes(slurm,
                                                                               tmp_path):
    """A 75 s walltime: workers retire at 60 s (+/- 4 s) and new jobs take over. 12 tests of
    15-25 s each on 2 workers keep each worker busy past its life even on an idle machine
    (9 tests once fitted into two lives there)."""
    before = job_ids(slurm)
    out = tmp_path / "out"
    done = yadecal("shear", slurm_config(tmp_path / "short.toml", walltime="00:01:15",
                                         timeout_s=60.0, repeats=4), "--out", out)
    assert done.returncode == 0, done.stderr
    # A test finished on a retiring worker, but not yet handed back, runs again and finds
    # itself in the store: reused, not stored twice.
    assert re.search(r"^12 tests: \d+ run, \d+ reused, 0 failed$", done.stdout, re.M), done.stdout
    results = stored_tests(out)
    assert len(results) == 12
    busy_s = sum(json.loads(path.read_text())["wall_time_s"] for path in results) / 2
    used = job_ids(slurm) - before
    assert len(used) > 2, f"no worker job was replaced ({busy_s:.0f} s of YADE per worker)"


def calibration_config(path: Path, executor: dict | None) -> Path:
    """Friction from 25 deg towards phi 30 deg on the tiny scene, stopped by a budget of two
    lines: the pilot and the step after it, so the outcome is fixed and cheap."""
    data = tiny_data()
    data["target"] = {"phi_deg": 30.0, "c_pa": 0.0, "phi_tol_deg": 0.5, "c_tol_pa": 100.0}
    data["calibration"] = {"max_simulations": 6, "parameters": {
        "friction_deg": {"start": 25.0, "min": 10.0, "max": 40.0}}}
    if executor:
        data["executor"] = executor
    return write_toml(path, data)


def outcome(out: Path) -> dict:
    report = json.loads((out / "calibration.json").read_text())
    return {key: report[key] for key in ("status", "parameters", "n_simulations", "phi_deg",
                                         "c_pa", "jacobian")} | {
        "points": [iteration["parameters"] for iteration in report["iterations"]]}


def test_a_calibration_killed_on_slurm_resumes_to_the_uninterrupted_outcome(slurm, tmp_path):
    local = yadecal("calibrate", calibration_config(tmp_path / "local.toml", None),
                    "--out", tmp_path / "local", "--jobs", "2")
    assert local.returncode == 4, local.stdout + local.stderr  # the budget, as planned
    executor = {"kind": "dask", "jobs": 2, "jobqueue": {
        "kind": "slurm", "cores": 1, "memory": "1GB", "walltime": "01:00:00",
        "log_directory": str(tmp_path / "slurm-logs")}}
    config = calibration_config(tmp_path / "slurm.toml", executor)
    out = tmp_path / "slurm"
    process = start("calibrate", config, "--out", out)
    journal = out / "journal.jsonl"
    # Killed while the second line runs: the pilot's line is journaled, the step's is not.
    wait_for(lambda: journal.exists() and len(journal.read_text().splitlines()) >= 2
             and job_running_yade(out), "the second line to start")
    process.kill()
    process.communicate()
    # Its workers lose their scheduler and end; their jobs leave the node to the next command.
    wait_for(lambda: not any(state in ("RUNNING", "PENDING") for _, state in slurm.jobs()),
             "the killed command's worker jobs to end", timeout=180)
    resumed = yadecal("calibrate", config, "--out", out)
    assert resumed.returncode == 4, resumed.stdout + resumed.stderr
    assert outcome(out) == outcome(tmp_path / "local")


def test_a_node_without_yade_stops_the_command_in_one_line(slurm, tmp_path):
    data = tiny_data()
    data["executor"] = {"kind": "dask", "jobs": 1, "jobqueue": {
        "kind": "slurm", "cores": 1, "memory": "1GB", "walltime": "01:00:00",
        "job_script_prologue": ["export PATH=/nonexistent"]}}
    out = tmp_path / "out"
    done = yadecal("shear", write_toml(tmp_path / "no-yade.toml", data), "--out", out,
                   timeout=WAIT_S)
    assert done.returncode == 2, done.stdout + done.stderr
    lines = [line for line in done.stderr.splitlines() if line.strip()]
    assert "Traceback" not in done.stderr, done.stderr
    assert lines[-1].startswith("Error: ") and "no-yade.toml" in lines[-1], lines[-1]
    assert "a worker job stopped: on " in lines[-1] and "YADE (yade) is not on PATH" in lines[-1]
    assert list((out / "worker-logs").iterdir())  # the job's own log is kept for the user
    assert not list(out.glob("runs/tests/*"))
