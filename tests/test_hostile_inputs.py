"""Inputs a hostile or careless user gives: every one refused with exit 2 and one line, before
anything is written (issue 28). The file system's refusals of --out are real (symlink loops,
FIFOs, /dev/null, immutable directories); a batch queue that refuses its jobs is a stand-in
`sbatch` script (a test double for Slurm, not for YADE); no YADE runs."""

from __future__ import annotations

import os
import shutil
import subprocess
from pathlib import Path

import pytest

from tests.conftest import TINY, stand_in_command, tiny_data
from tests.test_cli_errors import assert_input_error, invoke, one_line
from yadecal.testing.config_files import write_toml

pytest.importorskip("dask_jobqueue")


@pytest.fixture
def engine_found(monkeypatch):
    """YADE counts as installed without being looked up."""
    import importlib

    common = importlib.import_module("yadecal.cli.common")
    monkeypatch.setattr(common, "find_engine", lambda executable: None)


def _outs(tmp_path: Path) -> dict[str, Path]:
    """--out paths the file system refuses, each made for real."""
    loop = tmp_path / "loop"
    loop.symlink_to(loop)
    dangling = tmp_path / "dangling"
    dangling.symlink_to(tmp_path / "nowhere")
    fifo = tmp_path / "fifo"
    os.mkfifo(fifo)
    regular = tmp_path / "regular"
    regular.write_text("a file\n")
    return {
        "symlink loop": loop,
        "inside a symlink loop": loop / "run",
        "dangling link": dangling,
        "FIFO": fifo,
        "/dev/null": Path("/dev/null"),
        "regular file with a trailing slash": Path(f"{regular}/"),
        "under a regular file": regular / "run",
    }


@pytest.mark.parametrize("kind", [
    "symlink loop", "inside a symlink loop", "dangling link", "FIFO", "/dev/null",
    "regular file with a trailing slash", "under a regular file"])
@pytest.mark.parametrize("command", [["shear", "--normal-stress", "1e4"], ["shear"],
                                     ["calibrate"], ["calibrate", "--plan"]])
def test_out_the_file_system_refuses_is_exit_2_with_one_line(kind, command, tmp_path,
                                                             engine_found):
    out = _outs(tmp_path)[kind]
    config = _calibration_config(tmp_path)
    before = sorted(p.name for p in tmp_path.iterdir())
    result = invoke(command[0], config, *command[1:], "--out", out)
    assert result.exit_code == 2, result.output
    line = one_line(result.output)
    assert "--out" in line and str(out).rstrip("/") in line, line
    assert sorted(p.name for p in tmp_path.iterdir()) == before  # nothing created
    if kind == "regular file with a trailing slash":
        assert (tmp_path / "regular").read_text() == "a file\n"


def test_an_empty_out_is_refused(tmp_path, engine_found, monkeypatch):
    monkeypatch.chdir(tmp_path)
    for command in (["shear", TINY], ["calibrate", _calibration_config(tmp_path)]):
        before = sorted(tmp_path.iterdir())
        line = assert_input_error(invoke(*command, "--out", ""), "--out")
        assert "empty" in line
        assert sorted(tmp_path.iterdir()) == before


def test_an_immutable_out_directory_is_exit_2(tmp_path, engine_found):
    out = tmp_path / "frozen"
    out.mkdir()
    if shutil.which("chattr") is None or subprocess.run(
            ["chattr", "+i", str(out)], capture_output=True).returncode != 0:
        pytest.skip("this file system (or user) cannot make a directory immutable")
    try:
        line = assert_input_error(invoke("shear", TINY, "--normal-stress", "1e4", "--out",
                                         out), "--out")
        assert str(out) in line
        assert list(out.iterdir()) == []
    finally:
        subprocess.run(["chattr", "-i", str(out)], check=True)


@pytest.mark.parametrize("special", ["fifo", "/dev/null", "directory"])
@pytest.mark.parametrize("command", [["shear"], ["render", "--normal-stress", "1e4"],
                                     ["calibrate"], ["campaign"]])
def test_config_that_is_not_a_regular_file_is_refused_at_once(special, command, tmp_path):
    path = {"fifo": tmp_path / "config.toml", "/dev/null": Path("/dev/null"),
            "directory": tmp_path}[special]
    if special == "fifo":
        os.mkfifo(path)  # opening it for reading would block until a writer comes
    out = tmp_path / "out"
    extra = [] if command[0] == "render" else ["--out", out]
    result = invoke(command[0], path, *command[1:], *extra)
    assert result.exit_code == 2, result.output
    line = one_line(result.output)
    assert str(path) in line, line
    assert not out.exists()


def _calibration_config(tmp_path: Path, **executor) -> Path:
    data = tiny_data()
    data["target"] = {"phi_deg": 30.0, "c_pa": 0.0, "phi_tol_deg": 1.0, "c_tol_pa": 100.0}
    data["calibration"] = {"parameters": {"friction_deg": {"start": 25, "min": 10, "max": 40}}}
    if executor:
        data["executor"] = executor
    return write_toml(tmp_path / "calibrate.toml", data)


JOBQUEUE = {"kind": "slurm", "cores": 1, "memory": "1GB", "walltime": "01:00:00"}


@pytest.fixture
def refusing_sbatch(tmp_path, monkeypatch):
    """A stand-in for Slurm's sbatch that refuses every job, first on PATH."""
    return stand_in_command(tmp_path, "sbatch", "echo 'sbatch: error: invalid partition "
                            "specified: nosuch' >&2\nexit 1\n", monkeypatch)


@pytest.mark.parametrize("command", [["shear"], ["calibrate"], ["calibrate", "--plan"]])
def test_a_queue_that_refuses_the_first_job_stops_with_exit_2(command, tmp_path, engine_found,
                                                             refusing_sbatch):
    config = _calibration_config(tmp_path, kind="dask", jobs=2, jobqueue=JOBQUEUE)
    out = tmp_path / "out"
    result = invoke(command[0], config, *command[1:], "--out", out)
    line = assert_input_error(result, "refused the first worker job", out)
    assert "invalid partition specified: nosuch" in line and str(config) in line


def test_a_queue_without_its_submit_command_is_refused_before_out(tmp_path, engine_found,
                                                                  monkeypatch):
    config = _calibration_config(tmp_path, kind="dask", jobqueue=JOBQUEUE)
    monkeypatch.setenv("PATH", str(tmp_path / "empty"))
    out = tmp_path / "out"
    for command in (["shear"], ["calibrate"]):
        line = assert_input_error(invoke(command[0], config, "--out", out), "sbatch", out)
        assert "not on PATH" in line


def test_a_network_interface_that_does_not_exist_is_refused(tmp_path, engine_found,
                                                            refusing_sbatch):
    config = _calibration_config(tmp_path, kind="dask",
                                 jobqueue=JOBQUEUE | {"interface": "ib9-missing"})
    out = tmp_path / "out"
    line = assert_input_error(invoke("shear", config, "--out", out), "interface", out)
    assert "ib9-missing" in line


@pytest.mark.parametrize("normal_stress", ["30000", "40000"])
@pytest.mark.parametrize("command", ["shear", "render"])
def test_jenike_normal_stress_at_or_above_the_preshear_is_refused(normal_stress, command,
                                                                  tmp_path, engine_found):
    data = tiny_data()
    data["shear"].update({"procedure": "jenike", "preshear_normal_stress": 30e3,
                          "normal_stresses": [10e3, 20e3]})
    config = write_toml(tmp_path / "jenike.toml", data)
    out = tmp_path / "out"
    args = [command, config, "--normal-stress", normal_stress]
    args += ["--out", out] if command == "shear" else []
    line = assert_input_error(invoke(*args), "--normal-stress", out)
    assert "shear.preshear_normal_stress" in line
    # Control: a stress below the pre-shear renders.
    assert invoke("render", config, "--normal-stress", "15000").exit_code == 0


@pytest.mark.parametrize("executor", [
    '[executor]\nkind = "dask"\naddress = "tcp://login-node"\n',
    '[executor]\nkind = "dask"\n[executor.jobqueue]\nkind = "slurm"\ncores = 2\n'
    'memory = "0GB"\nwalltime = "01:00:00"\n',
    '[executor]\nkind = "dask"\n[executor.jobqueue]\nkind = "slurm"\ncores = 2\n'
    'memory = "2GB"\nwalltime = "01:75:00"\n',
])
def test_a_dry_run_checks_the_executor_before_writing_a_job_script(executor, tmp_path,
                                                                   engine_found):
    from tests.test_campaign_yade import write_campaign

    path = write_campaign(tmp_path / "c.campaign.toml", "grid", "values",
                          {"material.friction_deg": [20, 30]}, executor)
    out = tmp_path / "out"
    line = assert_input_error(invoke("campaign", path, "--dry-run", "--out", out),
                              "executor.", out)
    assert str(path) in line
