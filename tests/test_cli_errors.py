"""Mistakes reach the user as one clear line with the right exit status, before anything runs.

In-process through click's CliRunner and, for a few cases, through a real `python -m yadecal`
subprocess. No YADE is run; the lock test through a subprocess needs the YADE launcher to be
installed (it is found, never started).
"""

from __future__ import annotations

import importlib
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
from click.testing import CliRunner

from tests.conftest import ROOT, TINY, tiny_data
from tests.conftest import yadecal as run_yadecal
from yadecal.cli import main
from yadecal.cli.common import InputError
from yadecal.config import ConfigError
from yadecal.sim.store import file_lock
from yadecal.testing.config_files import write_toml

# The package exports the commands under the submodules' names, so import the modules by path.
shear_module = importlib.import_module("yadecal.cli.shear")
common_module = importlib.import_module("yadecal.cli.common")

BAD_CONFIGS = sorted((ROOT / "tests" / "bad_configs").glob("*.toml"))
INSTALL_TEXT = "apt-get install -y yade"


def expected_key(path: Path) -> str:
    first = path.read_text().splitlines()[0]
    match = re.fullmatch(r"# expect: (\S+)", first)
    assert match, f"{path} does not start with '# expect: dotted.key'"
    return match.group(1)


def expected_message(path: Path) -> str | None:
    second = path.read_text().splitlines()[1]
    match = re.fullmatch(r"# message: (.+)", second)
    return match.group(1) if match else None


def invoke(*args: str):
    return CliRunner().invoke(main, [str(arg) for arg in args])


def yadecal(*args: str, timeout: float = 120) -> subprocess.CompletedProcess:
    """conftest's runner from the source tree, with a time limit."""
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join(filter(None, [str(ROOT), env.get("PYTHONPATH")]))
    return run_yadecal(*args, cwd=ROOT, env=env, timeout=timeout)


def one_line(text: str) -> str:
    assert "Traceback" not in text, text
    lines = text.strip().splitlines()
    assert len(lines) == 1, text
    return lines[0]


class RanYade(Exception):
    """Raised by the stand-in for run_test: a command got as far as running a test."""


@pytest.fixture
def no_run(monkeypatch):
    """Replace run_test so a test can see whether a command tried to run anything."""
    calls = []

    def fake_run_test(test, store, *args, **kwargs):
        calls.append(test)
        raise RanYade(test)

    monkeypatch.setattr(shear_module, "run_test", fake_run_test)
    return calls


@pytest.fixture
def fake_engine(monkeypatch):
    """YADE counts as installed without being looked up (no YADE needed)."""
    monkeypatch.setattr(common_module, "find_engine", lambda executable: None)


def test_every_bad_config_names_its_expected_key():
    assert len(BAD_CONFIGS) >= 379
    keys = [expected_key(path) for path in BAD_CONFIGS]
    assert "(file)" in keys


@pytest.mark.parametrize("path", BAD_CONFIGS, ids=lambda path: path.stem)
def test_bad_config_stops_shear_and_render_with_one_line(path, tmp_path, no_run):
    key = expected_key(path)
    out = tmp_path / "out"
    for args in (["shear", path, "--out", out], ["shear", path, "--normal-stress", "1e4",
                                                  "--out", out],
                 ["render", path, "--normal-stress", "1e4"]):
        result = invoke(*args)
        assert result.exit_code == 2, (args, result.output)
        line = one_line(result.output)
        assert f"{path}: {key}: " in line, line
        message = expected_message(path)
        if message is not None:
            assert message in line
        assert not out.exists()
    assert no_run == []


@pytest.mark.parametrize("name", ["01_unknown_key_suggestion", "11_nan", "57_toml_syntax_error"])
def test_bad_config_through_a_real_process(name, tmp_path):
    path = ROOT / "tests" / "bad_configs" / f"{name}.toml"
    out = tmp_path / "out"
    for args in (["shear", path, "--out", out], ["render", path, "--normal-stress", "1e4"]):
        done = yadecal(*args)
        assert done.returncode == 2, done
        assert done.stdout == ""
        line = one_line(done.stderr)
        assert f"{path}: {expected_key(path)}: " in line
        assert not out.exists()


def test_missing_config_file(tmp_path, no_run):
    path = tmp_path / "nowhere.toml"
    out = tmp_path / "out"
    for args in (["shear", path, "--out", out], ["render", path, "--normal-stress", "1e4"]):
        result = invoke(*args)
        assert result.exit_code == 2
        line = one_line(result.output)
        assert f"{path}: (file): cannot read" in line
        assert "No such file" in line
    done = yadecal("shear", path, "--normal-stress", "1e4", "--out", out)
    assert done.returncode == 2
    assert str(path) in one_line(done.stderr)
    assert not out.exists()
    assert no_run == []


def test_directory_instead_of_config_file(tmp_path, no_run):
    directory = tmp_path / "configs.toml"
    directory.mkdir()
    out = tmp_path / "out"
    for args in (["shear", directory, "--out", out],
                 ["render", directory, "--normal-stress", "1e4"]):
        result = invoke(*args)
        assert result.exit_code == 2
        assert "Traceback" not in result.output
        assert "is a directory" in result.output
        assert str(directory) in result.output
    assert not out.exists()
    assert no_run == []


@pytest.fixture
def missing_yade_config(tmp_path) -> Path:
    data = tiny_data()
    data["yade"] = {"executable": "no-such-yade"}
    assert shutil.which("no-such-yade") is None
    return write_toml(tmp_path / "missing_yade.toml", data)


def test_yade_not_installed(missing_yade_config, tmp_path, no_run):
    out = tmp_path / "out"
    for extra in ([], ["--normal-stress", "1e4"]):
        result = invoke("shear", missing_yade_config, *extra, "--out", out)
        assert result.exit_code == 1, result.output
        line = one_line(result.output)
        assert INSTALL_TEXT in line
        assert "no-such-yade" in line
        assert not out.exists()
    assert no_run == []
    done = yadecal("shear", missing_yade_config, "--normal-stress", "1e4", "--out", out)
    assert done.returncode == 1
    assert INSTALL_TEXT in one_line(done.stderr)
    assert not out.exists()


def test_render_needs_no_yade(missing_yade_config):
    result = invoke("render", missing_yade_config, "--normal-stress", "1e4")
    assert result.exit_code == 0, result.output
    compile(result.output, "shear.py", "exec")
    assert "NORMAL_STRESS = 10000.0" in result.output


def test_output_directory_under_a_regular_file(tmp_path, fake_engine, no_run):
    blocker = tmp_path / "a_file"
    blocker.write_text("not a directory\n")
    for out in (blocker / "sub", blocker / "sub" / "deeper"):
        result = invoke("shear", TINY, "--normal-stress", "1e4", "--out", out)
        assert result.exit_code == 2, result.output
        line = one_line(result.output)
        assert f"--out: cannot use {out} as the output directory" in line
        assert blocker.read_text() == "not a directory\n"
    # --out naming the file itself is a usage mistake, caught by click before anything.
    result = invoke("shear", TINY, "--normal-stress", "1e4", "--out", blocker)
    assert result.exit_code == 2
    assert "Traceback" not in result.output and "is a file" in result.output
    assert blocker.read_text() == "not a directory\n"
    assert no_run == []


def test_output_directory_under_a_regular_file_real_process(tmp_path):
    if shutil.which("yade") is None:
        pytest.skip("the YADE launcher is not installed (yadecal checks for it first)")
    blocker = tmp_path / "a_file"
    blocker.write_text("")
    done = yadecal("shear", TINY, "--normal-stress", "1e4", "--out", blocker / "sub")
    assert done.returncode == 2, done
    assert "cannot use" in one_line(done.stderr)


@pytest.mark.skipif(os.geteuid() == 0, reason="root bypasses permission bits")
def test_output_directory_without_permission(tmp_path, fake_engine, no_run):
    parent = tmp_path / "locked"
    parent.mkdir()
    (parent / "existing").mkdir()
    parent.chmod(0o555)
    (parent / "existing").chmod(0o555)
    try:
        for out in (parent / "new", parent / "existing"):
            result = invoke("shear", TINY, "--normal-stress", "1e4", "--out", out)
            assert result.exit_code == 2, result.output
            assert str(out) in one_line(result.output)
    finally:
        (parent / "existing").chmod(0o755)
        parent.chmod(0o755)
    assert no_run == []


def test_held_lock_stops_the_command_before_it_runs(tmp_path, fake_engine, no_run):
    out = tmp_path / "out"
    # Control: with the directory free the command gets as far as running the test.
    result = invoke("shear", TINY, "--normal-stress", "1e4", "--out", out)
    assert isinstance(result.exception, RanYade)
    assert len(no_run) == 1
    with file_lock(out / ".yadecal.lock", blocking=False) as acquired:
        assert acquired
        for extra in (["--normal-stress", "1e4"], []):
            result = invoke("shear", TINY, *extra, "--out", out)
            assert result.exit_code == 1, result.output
            line = one_line(result.output)
            assert "another yadecal process" in line
            assert str(out) in line
    assert len(no_run) == 1


def test_held_lock_stops_a_real_process(tmp_path):
    if shutil.which("yade") is None:
        pytest.skip("the YADE launcher is not installed (yadecal checks for it first)")
    out = tmp_path / "out"
    with file_lock(out / ".yadecal.lock", blocking=False) as acquired:
        assert acquired
        done = yadecal("shear", TINY, "--normal-stress", "1e4", "--out", out, timeout=60)
    assert done.returncode == 1, done
    assert done.stdout == ""
    line = one_line(done.stderr)
    assert "another yadecal process" in line
    # It stopped before running: no run store, no script, no YADE output anywhere.
    assert sorted(p.name for p in out.rglob("*")) == [".yadecal.lock"]


@pytest.mark.parametrize(
    ("args", "command"),
    [([], main), (["shear"], main.commands["shear"]), (["render"], main.commands["render"])],
    ids=["yadecal", "shear", "render"],
)
def test_help(args, command):
    result = invoke(*args, "--help")
    assert result.exit_code == 0, result.output
    assert "Traceback" not in result.output
    for param in command.params:
        for option in param.opts:
            if option.startswith("-"):
                assert option in result.output, option
    if command is main:
        assert "shear" in result.output and "render" in result.output
        assert "--version" in result.output
    else:
        assert "CONFIG" in result.output
        assert "--normal-stress" in result.output


def test_help_through_a_real_process():
    done = yadecal("shear", "--help")
    assert done.returncode == 0
    for option in ("--normal-stress", "--seed", "--out", "--jobs", "--own-samples"):
        assert option in done.stdout


def test_disk_full_is_one_line_and_says_what_is_kept(tmp_path, fake_engine, monkeypatch):
    import errno

    def full(*_args, **_kwargs):
        raise OSError(errno.ENOSPC, "No space left on device", str(tmp_path / "x.json"))

    monkeypatch.setattr(shear_module, "run_test", full)
    result = invoke("shear", TINY, "--normal-stress", "1e4", "--out", tmp_path / "out")
    assert result.exit_code == 1
    line = one_line(result.output)
    assert "disk full" in line and "finished tests are kept" in line


# Issue 11, item 5: malformed values that used to end in a traceback, a usage text or a
# stale lock. Each is one line, exit 2, the option or key named, nothing written.

CONTROL = re.compile(r"[\x00-\x08\x0b-\x1f\x7f]")  # what a terminal would act on


@pytest.fixture
def no_line(monkeypatch):
    """Like no_run, for the whole-line mode of `shear`."""
    def fake_line(*args, **kwargs):
        raise RanYade(args)

    monkeypatch.setattr(shear_module, "run_failure_line", fake_line)


def assert_input_error(result, name: str, out: Path | None = None) -> str:
    assert result.exit_code == 2, result.output
    line = one_line(result.output)
    assert name in line, line
    assert not CONTROL.search(result.output.rstrip("\n")), repr(result.output)
    if out is not None:
        assert not out.exists(), sorted(out.rglob("*"))  # no .yadecal.lock either
    return line


@pytest.mark.parametrize("value", ["nan", "-nan", "inf", "1e309", "-inf", "0", "-1", "abc"])
def test_normal_stress_option_must_be_finite_and_positive(value, tmp_path, fake_engine, no_run):
    out = tmp_path / "out"
    for command in (["shear", TINY, "--out", out], ["render", TINY]):
        result = invoke(*command, "--normal-stress", value)
        assert_input_error(result, "--normal-stress", out)
    assert no_run == []


@pytest.mark.parametrize("value", [str(2**70), str(10**9 + 1), "-1", str(10**400)])
def test_seed_option_is_bounded(value, tmp_path, fake_engine, no_run):
    out = tmp_path / "out"
    for command in (["shear", TINY, "--out", out], ["render", TINY]):
        result = invoke(*command, "--normal-stress", "1e4", "--seed", value)
        assert_input_error(result, "--seed", out)
    assert no_run == []


@pytest.mark.parametrize("command", ["shear", "calibrate", "campaign"])
def test_jobs_option_is_bounded(command, tmp_path, fake_engine, no_run, no_line):
    out = tmp_path / "out"
    result = invoke(command, TINY, "--jobs", str(10**6), "--out", out)
    assert_input_error(result, "--jobs", out)


@pytest.mark.parametrize("command", ["shear", "calibrate", "campaign"])
@pytest.mark.parametrize("out", ["a" * 4000, "a" * 300, "/".join(["abc"] * 1400)],
                         ids=["4000_chars", "300_char_name", "5600_char_path"])
def test_out_the_file_system_refuses_is_an_input_error(command, out, tmp_path, monkeypatch,
                                                        fake_engine, no_run, no_line):
    monkeypatch.chdir(tmp_path)
    result = invoke(command, TINY, "--out", out)
    assert_input_error(result, "--out")
    assert list(tmp_path.iterdir()) == []


def test_out_of_4000_characters_through_a_real_process(tmp_path):
    done = yadecal("shear", TINY, "--normal-stress", "1e4", "--out", tmp_path / ("a" * 4000))
    assert done.returncode == 2, done
    assert done.stdout == ""
    assert "--out" in one_line(done.stderr)
    assert list(tmp_path.iterdir()) == []


def test_normal_stress_nan_through_a_real_process_leaves_no_lock(tmp_path):
    out = tmp_path / "out"
    done = yadecal("shear", TINY, "--normal-stress", "nan", "--out", out)
    assert done.returncode == 2, done
    assert "--normal-stress" in one_line(done.stderr)
    assert not out.exists()


def test_usage_mistakes_are_one_line(tmp_path, no_run):
    for args in (["shear"], ["shear", TINY, "--no-such-option"], ["no-such-command"],
                 ["render", TINY], ["shear", TINY, "--jobs", "many"]):
        result = invoke(*args)
        assert result.exit_code == 2, (args, result.output)
        assert "--help" in one_line(result.output)


def generated(tmp_path: Path, name: str, **changes) -> Path:
    """The tiny config with some [shear] or [box] values written verbatim."""
    text = TINY.read_text()
    for key, value in changes.items():
        text = re.sub(rf"(?m)^{key} = .*$", f"{key} = {value}", text)
    path = tmp_path / f"{name}.toml"
    path.write_text(text)
    return path


def test_forty_thousand_normal_stresses_stop_at_once(tmp_path, no_run, no_line):
    """They took 21 s to check for duplicates (quadratic), then tried to run 40,000 tests."""
    values = ", ".join(str(1000 + i) for i in range(40_000))
    path = generated(tmp_path, "many", normal_stresses=f"[{values}]")
    out = tmp_path / "out"
    result = invoke("shear", path, "--out", out)
    assert_input_error(result, f"{path}: shear.normal_stresses: ", out)
    assert "got 40000 values" in result.output


def test_integer_beyond_the_raised_digit_limit(tmp_path, no_run):
    path = generated(tmp_path, "digits", seed="9" * 100_001)
    out = tmp_path / "out"
    limit = sys.get_int_max_str_digits()
    result = invoke("shear", path, "--normal-stress", "1e4", "--out", out)
    assert_input_error(result, f"{path}: (file): invalid TOML: an integer of more than", out)
    assert sys.get_int_max_str_digits() == limit


def test_integer_over_4300_digits_is_named_and_the_limit_restored(tmp_path, no_run):
    path = generated(tmp_path, "digits", seed="9" * 5000)
    limit = sys.get_int_max_str_digits()
    result = invoke("render", path, "--normal-stress", "1e4")
    line = assert_input_error(result, f"{path}: shear.seed: ")
    assert "an integer of 5000 digits" in line
    assert sys.get_int_max_str_digits() == limit


@pytest.mark.parametrize("depth", [3000, 100_000])
def test_deeply_nested_arrays(depth, tmp_path, no_run):
    path = generated(tmp_path, "nested", seed="[" * depth + "]" * depth)
    out = tmp_path / "out"
    result = invoke("shear", path, "--normal-stress", "1e4", "--out", out)
    assert_input_error(result, f"{path}: (file): invalid TOML: ", out)


ESCAPING = sorted(path for path in BAD_CONFIGS if any(
    word in path.stem for word in ("newline", "escape", "tab_in", "bidi", "separator", "nul_in")))


@pytest.mark.parametrize("path", ESCAPING, ids=lambda path: path.stem)
def test_control_characters_are_printed_escaped_by_a_real_process(path, tmp_path):
    done = yadecal("render", path, "--normal-stress", "1e4")
    assert done.returncode == 2, done
    assert not CONTROL.search(done.stderr.rstrip("\n")), repr(done.stderr)
    assert not re.search("[\u2028\u2029\u202a-\u202e]", done.stderr), repr(done.stderr)
    assert f"{path}: {expected_key(path)}: " in one_line(done.stderr)


def test_control_characters_in_a_path_are_printed_escaped(tmp_path, no_run):
    path = tmp_path / "bad\x1b]0;title\x07\nname.toml"
    result = invoke("render", path, "--normal-stress", "1e4")
    line = assert_input_error(result, "(file): cannot read")
    assert "bad\\x1b]0;title\\x07\\nname.toml" in line
    result = invoke("status", tmp_path / "no\nstore")
    assert "no\\nstore" in assert_input_error(result, "no run store")


def test_escaping_corpus_covers_the_reported_cases():
    stems = {path.stem for path in ESCAPING}
    assert {"86_newline_in_key", "87_escape_sequence_in_key"} <= stems
    assert len(BAD_CONFIGS) >= 379


def test_a_program_name_with_control_characters_is_printed_escaped(tmp_path, no_run):
    path = tmp_path / "odd_yade.toml"
    path.write_text('[yade]\nexecutable = "no-such-yade\\u001b]0;title\\u0007\\n"\n'
                    + TINY.read_text())
    out = tmp_path / "out"
    result = invoke("shear", path, "--normal-stress", "1e4", "--out", out)
    assert result.exit_code == 1, result.output
    assert "no-such-yade\\x1b]0;title\\x07\\n" in one_line(result.output)
    assert not CONTROL.search(result.output.rstrip("\n")), repr(result.output)
    assert not out.exists()


def test_a_campaign_of_too_many_tests_stops_at_once(tmp_path, no_run):
    stresses = ", ".join(f"{10 + i}e3" for i in range(10))
    base = generated(tmp_path, "base", normal_stresses=f"[{stresses}]", repeats="1000")
    path = tmp_path / "big.campaign.toml"
    path.write_text(f'base = "{base.name}"\n[design]\nkind = "grid"\n[design.values]\n'
                    f'"material.friction_deg" = [{", ".join(map(str, range(20, 31)))}]\n')
    out = tmp_path / "out"
    result = invoke("campaign", path, "--out", out)
    line = assert_input_error(result, f"{path}: design: ", out)
    assert "11 points of 110000 tests" in line


@pytest.mark.parametrize("name", ["a" * 4000, "a" * 300])
def test_status_or_config_path_the_file_system_refuses(name, tmp_path, monkeypatch):
    """status: os.stat raised ENAMETOOLONG through Path.is_dir, a traceback."""
    monkeypatch.chdir(tmp_path)
    assert_input_error(invoke("status", name), "DIRECTORY")
    done = yadecal("shear", tmp_path / name, "--normal-stress", "1e4")
    assert done.returncode == 2, done
    assert "(file): cannot read: File name too long" in one_line(done.stderr)


def _dask_config(tmp_path: Path, address: str = "tcp://127.0.0.1:8786") -> Path:
    """The tiny scene with a calibration and kind = "dask" tests at `address`."""
    data = tiny_data()
    data["target"] = {"phi_deg": 30.0, "c_pa": 0.0, "phi_tol_deg": 1.0, "c_tol_pa": 100.0}
    data["calibration"] = {"parameters": {"friction_deg": {"start": 25, "min": 10, "max": 40}}}
    data["executor"] = {"kind": "dask", "address": address}
    return write_toml(tmp_path / "dask.toml", data)


@pytest.mark.parametrize("command", ["shear", "calibrate"])
def test_jobs_with_a_dask_scheduler_address_is_refused(command, tmp_path, fake_engine, no_run,
                                                       no_line):
    path, out = _dask_config(tmp_path), tmp_path / "out"
    result = invoke(command, path, "--jobs", "2", "--out", out)
    line = assert_input_error(result, "--jobs", out)
    assert f"executor.address in {path}" in line


def test_every_error_that_is_a_mistake_in_the_input_is_a_yadecal_error():
    from yadecal.calibration.evidence.journal import JournalMismatch
    from yadecal.errors import YadecalError
    from yadecal.sim.dask_executor import NodeCheckFailed, SubmissionError

    for error in (ConfigError, InputError, JournalMismatch, SubmissionError, NodeCheckFailed):
        assert issubclass(error, YadecalError), error


def test_a_yadecal_error_from_any_layer_is_one_line_and_exit_2(tmp_path, monkeypatch):
    from yadecal.errors import YadecalError

    status_module = importlib.import_module("yadecal.cli.status")

    def survey(directory):
        raise YadecalError(f"{directory}: runs: a made-up mistake; fix it")

    monkeypatch.setattr(status_module, "survey", survey)
    (tmp_path / "runs").mkdir()
    result = CliRunner().invoke(main, ["status", str(tmp_path)])
    assert result.exit_code == 2, result.output
    assert result.output == f"Error: {tmp_path}: runs: a made-up mistake; fix it\n"
