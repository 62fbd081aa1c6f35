"""Append-only JSON-lines journal of failure-line evaluations.

One evaluation costs minutes of YADE.  The calibrator is deterministic, so a run restarted after
kill -9 or a power cut replays the journaled evaluations instead of repeating them (the idea of
Optuna's journal storage): every record is one line, flushed and fsynced before the run goes on.
"""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np


def _point_key(point: dict[str, float]) -> tuple[tuple[str, float], ...]:
    """Float-exact key: a deterministic replay reproduces the very same floats."""
    return tuple(sorted((name, float(value)) for name, value in point.items()))


def _jsonable(value):
    """Let the extras of a result (its to_dict()) carry numpy scalars and arrays."""
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, np.ndarray):
        return value.tolist()
    raise TypeError(f"cannot store a {type(value).__name__} in the journal")


def _fsync_directory(path: Path) -> None:
    """Make a newly created file's directory entry durable, not only its content."""
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


class Journal:
    """Evaluations keyed by their exact point; a record is {"point": {...}, "result": {...}}."""

    def __init__(self, path: str | os.PathLike[str]):
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self.records: list[dict] = []
        self._index: dict[tuple[tuple[str, float], ...], dict] = {}
        if self.path.exists():
            self._load()

    def _load(self) -> None:
        """Read all complete lines; a torn last line (no newline: the write was cut) is cut away."""
        data = self.path.read_bytes()
        *lines, torn = data.split(b"\n")
        for number, line in enumerate(lines, start=1):
            try:
                record = json.loads(line)
            except ValueError:
                raise ValueError(f"{self.path}:{number}: corrupt journal record") from None
            self._add(record)
        if torn:
            with open(self.path, "r+b") as file:
                file.truncate(len(data) - len(torn))
                file.flush()
                os.fsync(file.fileno())

    def _add(self, record: dict) -> None:
        self.records.append(record)
        self._index.setdefault(_point_key(record["point"]), record)

    def lookup(self, point: dict[str, float]) -> dict | None:
        """The first record evaluated at exactly this point, or None."""
        return self._index.get(_point_key(point))

    def append(self, point: dict[str, float], result: dict) -> None:
        """Write one record as one line and fsync it before returning."""
        line = json.dumps({"point": point, "result": result}, default=_jsonable) + "\n"
        created = not self.path.exists()
        with open(self.path, "a", encoding="utf-8") as file:
            file.write(line)
            file.flush()
            os.fsync(file.fileno())
        if created:
            _fsync_directory(self.path.parent)
        self._add(json.loads(line))
