"""Each word of a run's outcome is defined once: the failure kinds and a test's status in
yadecal.sim.outcomes, the run-store kinds in yadecal.sim.store. The YADE script gets its
kinds rendered in as literals; old result.json files, written when these were plain
strings, read and write back the same."""

from __future__ import annotations

import ast
import json
import re
from pathlib import Path

import pytest

from tests.conftest import tiny_config
from yadecal.sim import checks, runner
from yadecal.sim.outcomes import FailureKind, TestStatus
from yadecal.sim.scripts import render_shear_script
from yadecal.sim.store import RESULT_FILE, RunStore, StoreKind, write_json_atomic

ROOT = Path(__file__).resolve().parent.parent
OUTCOMES = ROOT / "yadecal" / "sim" / "outcomes.py"


def _sources() -> list[Path]:
    files = [p for p in (ROOT / "yadecal").rglob("*.py") if "templates" not in p.parts]
    return sorted(files) + sorted(p for p in (ROOT / "templates").iterdir() if p.is_file())


@pytest.mark.parametrize("kind", list(FailureKind), ids=str)
def test_no_failure_kind_is_spelled_outside_its_enum(kind):
    """Not as a quoted literal in the package or the template: code names the member, the
    script the constant rendered from it."""
    quoted = re.compile(rf"""(['"]){re.escape(kind.value)}\1""")
    spelled = [f"{path.relative_to(ROOT)}:{number}"
               for path in _sources() if path != OUTCOMES
               for number, line in enumerate(path.read_text().splitlines(), 1)
               if quoted.search(line)]
    assert not spelled, spelled


def test_a_status_is_ok_or_a_failure_kind():
    assert {s.value for s in TestStatus} == {"ok"} | {k.value for k in FailureKind}
    assert TestStatus.OK.failure is None
    for kind in FailureKind:
        assert TestStatus(kind) == kind and TestStatus(kind).failure is kind
        assert TestStatus[kind.name].value == kind.value


def test_the_policies_name_failure_kinds():
    for policy in (checks.SMALLER_TIMESTEP, checks.ANOTHER_SEED, checks.ENVIRONMENTAL):
        assert policy and all(isinstance(kind, FailureKind) for kind in policy)


def _fail_calls(tree: ast.Module) -> list[ast.Call]:
    return [node for node in ast.walk(tree) if isinstance(node, ast.Call)
            and isinstance(node.func, ast.Name) and node.func.id == "fail"]


def _scripts() -> list[str]:
    jenike = tiny_config(shear={"procedure": "jenike", "preshear_normal_stress": 4e4})
    return [render_shear_script(tiny_config(), 2e4, 1),
            render_shear_script(tiny_config(), None, 1, mode="prepare"),
            render_shear_script(tiny_config(), 2e4, 1, mode="consolidate"),
            render_shear_script(jenike, 2e4, 1, mode="preshear"),
            render_shear_script(jenike, 2e4, 1)]


@pytest.mark.parametrize("script", _scripts(), ids=range(5))
def test_the_script_reports_only_failure_kinds_rendered_from_the_enum(script):
    """Every fail() names a module constant, and each constant is a FailureKind's value
    written as a literal."""
    tree = ast.parse(script)
    constants = {
        node.targets[0].id: node.value for node in tree.body
        if isinstance(node, ast.Assign) and isinstance(node.targets[0], ast.Name)
    }
    calls = _fail_calls(tree)
    assert calls
    for call in calls:
        first = call.args[0]
        assert isinstance(first, ast.Name), ast.unparse(call)
        value = ast.literal_eval(constants[first.id])
        assert value == FailureKind[first.id].value, first.id


def test_the_script_kinds_are_the_ones_the_script_can_report():
    """The shared ones are seen by yadecal too; the rest only the script diagnoses."""
    reported = {call.args[0].id for script in _scripts()
                for call in _fail_calls(ast.parse(script))}
    assert reported == {"EXPLODED", "ESCAPED", "BAD_PACKING", "NOT_SETTLED",
                        "NOT_CONSOLIDATED", "NOT_STEADY", "MISSING_SAMPLE"}


def test_every_failure_kind_is_explained_in_the_troubleshooting_page():
    text = (ROOT / "docs" / "troubleshooting.md").read_text()
    missing = [kind.value for kind in FailureKind if f"`{kind.value}`" not in text]
    assert not missing


def test_the_store_kinds_are_the_folders_of_existing_stores():
    assert [k.value for k in StoreKind] == ["tests", "samples", "consolidated", "presheared"]


def _reported(directory: Path, kind: str, message: str) -> checks.FinishedRun:
    """A run whose script stopped with fail(kind, message)."""
    (directory / "failure.json").write_text(json.dumps({"kind": kind, "message": message}))
    return checks.FinishedRun(directory, exit_code=3, timed_out=False)


def test_a_kind_the_script_reports_becomes_its_member(tmp_path):
    run = _reported(tmp_path, "not_settled", "still moving")
    failure = checks.first_failure(run)
    assert failure == checks.Failure(FailureKind.NOT_SETTLED, "still moving")
    assert failure.kind is FailureKind.NOT_SETTLED


def test_a_kind_no_enum_knows_is_a_script_error(tmp_path):
    failure = checks.first_failure(_reported(tmp_path, "melted", "too hot"))
    assert failure.kind is FailureKind.SCRIPT_ERROR
    assert "'melted'" in failure.message and "too hot" in failure.message


# A result.json as yadecal wrote it before the enums: statuses are plain strings.
OLD_RESULT = {
    "status": "exploded",
    "failure_message": "non-finite force (the retries failed too: exploded, not_settled)",
    "reusable": True,
    "key": "0123456789abcdef0123",
    "attempts": [
        {"status": "exploded", "failure_message": "non-finite force", "seed": 1,
         "timestep_safety": 0.5, "wall_time_s": 3.5, "stderr_file": "attempt-1/stderr.txt"},
        {"status": "not_settled", "failure_message": "kinetic energy", "seed": 1,
         "timestep_safety": 0.125, "wall_time_s": 9.0, "stderr_file": "stderr.txt"},
    ],
    "consolidation": {"key": "c", "reused": True, "wall_time_s": 0.0},
}


def _as_enums(result: dict) -> dict:
    """The result as this yadecal builds it, every status a TestStatus member."""
    attempts = [a | {"status": TestStatus(a["status"])} for a in result["attempts"]]
    return result | {"status": TestStatus(result["status"]), "attempts": attempts}


def test_an_old_result_loads_compares_and_writes_back_identical(tmp_path):
    store = RunStore(tmp_path / "runs")
    directory = store.fresh_directory(StoreKind.TESTS, OLD_RESULT["key"])
    old_text = json.dumps(OLD_RESULT, indent=2, sort_keys=True)
    (directory / RESULT_FILE).write_text(old_text)
    assert (tmp_path / "runs" / "tests" / OLD_RESULT["key"]).is_dir()  # the old layout

    loaded = store.finished(StoreKind.TESTS, OLD_RESULT["key"])
    assert loaded == OLD_RESULT
    assert loaded["status"] == FailureKind.EXPLODED == TestStatus.EXPLODED
    assert TestStatus(loaded["status"]).failure is FailureKind.EXPLODED
    assert loaded["status"] in checks.SMALLER_TIMESTEP
    assert not runner.TestRecord(loaded, directory, reused=True).ok
    assert [d for d, _ in store.results(StoreKind.TESTS)] == [directory]

    write_json_atomic(directory / RESULT_FILE, _as_enums(loaded))
    assert (directory / RESULT_FILE).read_text() == old_text
    assert store.finished("tests", OLD_RESULT["key"]) == OLD_RESULT  # a plain str still works


def test_an_ok_result_written_with_the_enum_is_the_old_json(tmp_path):
    old = {"status": "ok", "reusable": True}
    path = tmp_path / RESULT_FILE
    write_json_atomic(path, {"status": TestStatus.OK, "reusable": True})
    assert json.loads(path.read_text()) == old
    assert path.read_text() == json.dumps(old, indent=2, sort_keys=True)
    assert runner.TestRecord(json.loads(path.read_text()), tmp_path, reused=True).ok
