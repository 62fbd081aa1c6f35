"""A live progress line on stderr: finished / running / failed, elapsed and estimated time.

On a terminal the line redraws in place; otherwise (CI logs, nohup) one plain line is
printed per finished test, so logs stay readable.
"""

from __future__ import annotations

import sys
import threading
import time
from typing import TextIO


def _clock(seconds: float) -> str:
    seconds = int(max(seconds, 0))
    return f"{seconds // 3600:d}:{seconds // 60 % 60:02d}:{seconds % 60:02d}"


class Progress:
    def __init__(self, total: int, title: str = "tests", stream: TextIO | None = None):
        self.total = total
        self.title = title
        self.stream = stream or sys.stderr
        self.interactive = self.stream.isatty()
        self.start = time.monotonic()
        self.running = self.done = self.failed = self.reused = 0
        self.slots = 0  # most tests seen running at once: the pool's width, for the estimate
        self.run_seconds: list[float] = []
        self._lock = threading.Lock()

    def started(self) -> None:
        with self._lock:
            self.running += 1
            self.slots = max(self.slots, self.running)

    def finished(self, record: object) -> None:
        with self._lock:
            self.done += 1
            if getattr(record, "reused", False):
                self.reused += 1
            else:
                self.running = max(self.running - 1, 0)
                self.run_seconds.append(_wall_time(record))
            if not getattr(record, "ok", True):
                self.failed += 1
        if not self.interactive:
            self._write(self.line() + "\n")

    def eta(self) -> float | None:
        """Mean time of the runs finished so far times the remaining runs, over the pool.

        The pool's width is the most tests seen running at once: at the moment a test
        finishes, the next has not started yet, so the running count is one short."""
        remaining = self.total - self.done
        if not self.run_seconds or remaining == 0:
            return None
        parallel = max(min(self.slots, remaining), 1)
        return sum(self.run_seconds) / len(self.run_seconds) * remaining / parallel

    def line(self) -> str:
        eta = self.eta()
        text = (
            f"{self.title}: {self.done}/{self.total} finished ({self.reused} reused), "
            f"{self.running} running, {self.failed} failed, "
            f"elapsed {_clock(time.monotonic() - self.start)}"
        )
        return text + (f", about {_clock(eta)} left" if eta is not None else "")

    def refresh(self) -> None:
        if self.interactive:
            self._write("\r\033[K" + self.line())

    def close(self) -> None:
        if self.interactive:
            self._write("\r\033[K" + self.line() + "\n")

    def _write(self, text: str) -> None:
        self.stream.write(text)
        self.stream.flush()


def _wall_time(record: object) -> float:
    result = getattr(record, "result", {})
    return float(result.get("wall_time_s", 0.0)) if isinstance(result, dict) else 0.0
