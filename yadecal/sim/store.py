"""Content-addressed run directories: re-running a test is finding it.

A run directory is named by a hash of what determines its result (the rendered script and
the YADE version). A run counts as finished only when its `result.json` exists and does not
say `"reusable": false` (a failure of the machine); that file is written last and
atomically, so a directory left half-written by a kill is recognised and run again from
scratch.
"""

from __future__ import annotations

import fcntl
import hashlib
import json
import math
import os
import shutil
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from enum import StrEnum
from pathlib import Path

import numpy as np

from yadecal.sim.test_result import ResultFormatError, TestResult

RESULT_FILE = "result.json"
STORE_DIR = "runs"  # an output directory's run store: DIR/runs


class StoreKind(StrEnum):
    """The kinds of run a store holds, each in its own folder `root/<kind>/<key>/`: shear
    tests and the stages they share (a poured sample, a consolidated scene, a Jenike
    pre-shear). The folder names are the values, so stores written before this type read
    the same."""

    TESTS = "tests"
    SAMPLES = "samples"
    CONSOLIDATED = "consolidated"
    PRESHEARED = "presheared"


def json_safe(value):
    """JSON-ready without NaN or infinity, which strict JSON has no words for: None instead,
    in dicts, lists and tuples at any depth (tuples become lists); numpy scalars become the
    Python numbers they hold."""
    if isinstance(value, dict):
        return {k: json_safe(v) for k, v in value.items()}
    if isinstance(value, tuple | list):
        return [json_safe(v) for v in value]
    if isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def content_key(*parts: str) -> str:
    digest = hashlib.sha256()
    for part in parts:
        digest.update(part.encode())
        digest.update(b"\0")
    return digest.hexdigest()[:20]


def write_atomic(path: str | os.PathLike[str], write: Callable[[Path], None]) -> None:
    """`write(tmp)` fills a temporary file, which is fsynced and renamed onto `path`: a kill
    at any moment leaves the old file or the new one, never a partial one."""
    path = Path(path)
    tmp = path.with_name(path.name + ".tmp")
    write(tmp)
    with open(tmp, "rb+") as handle:
        os.fsync(handle.fileno())
    os.replace(tmp, path)


def write_json_atomic(path: Path, data: object) -> None:
    def dump(tmp: Path) -> None:
        with open(tmp, "w") as handle:
            json.dump(data, handle, indent=2, sort_keys=True, allow_nan=False)

    write_atomic(path, dump)


def read_json(path: Path) -> dict:
    with open(path) as handle:
        return json.load(handle)


@contextmanager
def file_lock(path: Path, blocking: bool = True) -> Iterator[bool]:
    """An flock on `path`; yields False when `blocking` is off and someone else holds it."""
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, "a") as handle:
        flags = fcntl.LOCK_EX | (0 if blocking else fcntl.LOCK_NB)
        try:
            fcntl.flock(handle, flags)
        except BlockingIOError:
            yield False
            return
        try:
            yield True
        finally:
            fcntl.flock(handle, fcntl.LOCK_UN)


class RunStore:
    """`root/<kind>/<key>/` for each StoreKind: shear tests, prepared samples, consolidated
    scenes, Jenike pre-shears."""

    def __init__(self, root: Path):
        self.root = Path(root)

    @classmethod
    def of_output(cls, out: str | os.PathLike[str]) -> RunStore:
        """The run store of an output directory (`yadecal shear ... --out DIR`)."""
        return cls(Path(out) / STORE_DIR)

    def directory(self, kind: StoreKind, key: str) -> Path:
        return self.root / kind / key

    def results(self, kind: StoreKind) -> list[tuple[Path, dict]]:
        """(run directory, result) of every run of `kind` that wrote a readable result, in
        key order, failures of the machine included: what was run, not what can be reused."""
        found = []
        for path in sorted(self.root.glob(f"{kind}/*/{RESULT_FILE}")):
            try:
                found.append((path.parent, read_json(path)))
            except (OSError, json.JSONDecodeError):
                continue  # not a result this store wrote
        return found

    def finished(self, kind: StoreKind, key: str) -> dict | None:
        """The stored result, unless it records a failure of the machine (a timeout, a broken
        launcher: `"reusable": false`), which the next command runs again."""
        path = self.directory(kind, key) / RESULT_FILE
        try:
            result = read_json(path)
        except (FileNotFoundError, json.JSONDecodeError):
            return None
        return result if result.get("reusable", True) else None

    def finished_test(self, key: str) -> TestResult | None:
        """The stored result of a shear test, as `finished` decides, read as a TestResult;
        None too for a file that is not a test's result (no status, an unknown status)."""
        found = self.finished(StoreKind.TESTS, key)
        try:
            return None if found is None else TestResult.from_json(found)
        except ResultFormatError:
            return None

    def test_results(self) -> list[tuple[Path, TestResult]]:
        """`results` of the shear tests, each read as a TestResult (files that are not
        left out)."""
        found = []
        for directory, data in self.results(StoreKind.TESTS):
            try:
                found.append((directory, TestResult.from_json(data)))
            except ResultFormatError:
                continue
        return found

    def write_test(self, key: str, result: TestResult) -> None:
        """A shear test's result.json, written last and atomically (see the module)."""
        write_json_atomic(self.directory(StoreKind.TESTS, key) / RESULT_FILE, result.to_json())

    def fresh_directory(self, kind: StoreKind, key: str) -> Path:
        """An empty directory for a run, clearing what an interrupted attempt left."""
        directory = self.directory(kind, key)
        if directory.exists():
            shutil.rmtree(directory)
        directory.mkdir(parents=True)
        return directory

    @contextmanager
    def claim(self, kind: StoreKind, key: str) -> Iterator[None]:
        """Serialise work on one key across threads and processes (a shared sample)."""
        with file_lock(self.root / "locks" / f"{kind}-{key}.lock"):
            yield
