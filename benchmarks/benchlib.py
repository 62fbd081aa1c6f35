"""Shared plumbing of the benchmarks: arguments, machine record, tables, result files.

Every benchmark is a module of the `benchmarks` package, run from the repository root as
`python3 -m benchmarks.NAME [--quick]` (the root is then on the import path, so is yadecal
with its test doubles, yadecal.testing). It prints one or more tables and writes
`benchmarks/results/NAME.json` (everything measured, plus the machine and the command line)
and `benchmarks/results/NAME.md` (the same tables as markdown).
"""

from __future__ import annotations

import argparse
import datetime as _dt
import json
import math
import os
import platform
import shlex
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from pathlib import Path

from yadecal.config import Config, parse_config
from yadecal.sim.runner import SCRIPT_FILE
from yadecal.sim.store import RESULT_FILE, RunStore, StoreKind, json_safe

ROOT = Path(__file__).resolve().parent.parent
CAMPAIGNS = ROOT / "campaigns"
TINY = CAMPAIGNS / "tiny.toml"
QUICKSTART = CAMPAIGNS / "quickstart.toml"
RESULTS = Path(__file__).resolve().parent / "results"


def parser(description: str) -> argparse.ArgumentParser:
    """The options every benchmark has: --quick, --results-dir, --workdir, --keep."""
    p = argparse.ArgumentParser(description=description)
    p.add_argument(
        "--quick", action="store_true",
        help="smallest possible settings (a smoke test that proves the benchmark runs "
             "end to end; its numbers are not a measurement)",
    )
    p.add_argument(
        "--results-dir", type=Path, default=RESULTS,
        help="where NAME.json and NAME.md go [default: benchmarks/results]",
    )
    p.add_argument(
        "--workdir", type=Path, default=None,
        help="directory for the run stores [default: a fresh temporary directory]",
    )
    p.add_argument(
        "--keep", action="store_true",
        help="keep the run stores (yadecal outputs) after the benchmark instead of deleting them",
    )
    return p


@contextmanager
def workdir(args: argparse.Namespace, name: str) -> Iterator[Path]:
    """A fresh directory for the benchmark's run stores; removed afterwards unless --keep."""
    if args.workdir is not None:
        base = args.workdir.resolve()
        base.mkdir(parents=True, exist_ok=True)
        path = Path(tempfile.mkdtemp(prefix=f"{name}-", dir=base))
    else:
        path = Path(tempfile.mkdtemp(prefix=f"yadecal-bench-{name}-"))
    try:
        yield path
    finally:
        if args.keep or args.workdir is not None:
            log(f"run stores kept in {path}")
        else:
            shutil.rmtree(path, ignore_errors=True)


def log(message: str) -> None:
    print(f"[bench] {message}", file=sys.stderr, flush=True)


def varied(config: Config, section: str, **changes) -> Config:
    """A config with keys of one section replaced, validated again as a whole, as a TOML
    file with those values would be (ConfigError if the change makes it invalid)."""
    data = config.to_dict()
    data.setdefault(section, {}).update(changes)
    return parse_config(data, config.source)


def with_shear(config: Config, **changes) -> Config:
    """A config with [shear] keys replaced (repeats, normal_stresses, ...), validated."""
    if "normal_stresses" in changes:
        changes["normal_stresses"] = [float(s) for s in changes["normal_stresses"]]
    return varied(config, "shear", **changes)


# -- machine -------------------------------------------------------------------------------


def cpu_model() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.lower().startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown"


def nproc() -> int:
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:
        return os.cpu_count() or 1


def _git(*argv: str) -> str | None:
    try:
        done = subprocess.run(
            ["git", *argv], cwd=ROOT, capture_output=True, text=True, timeout=10, check=True
        )
    except (OSError, subprocess.SubprocessError):
        return None
    return done.stdout.strip()


def machine(executable: str = "yade") -> dict:
    """What the numbers were measured on, and how loaded the machine was at the start."""
    from yadecal.sim.engine import find_engine

    engine = find_engine(executable)
    status = _git("status", "--porcelain")
    return {
        "nproc": nproc(),
        "cpu_count": os.cpu_count(),
        "cpu_model": cpu_model(),
        "yade_version": engine.version,
        "yade_launcher": engine.launcher,
        "yade_interpreter": engine.interpreter,
        "python": sys.version.split()[0],
        "platform": platform.platform(),
        "load_average_start": list(os.getloadavg()),
        "git_commit": _git("rev-parse", "HEAD"),
        "git_dirty": bool(status) if status is not None else None,
        "date_utc": _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds"),
    }


def command_line() -> str:
    """The command as run, with the interpreter's full path (a venv shows as such); a module
    run with `-m` shows as such, not as the path of its file."""
    spec = getattr(sys.modules.get("__main__"), "__spec__", None)
    program = ["-m", spec.name] if spec is not None and spec.name else sys.argv[:1]
    return shlex.join([sys.executable, *program, *sys.argv[1:]])


def warn_if_loaded(info: dict) -> str | None:
    """A note for the report when other work was running (timings are then distorted)."""
    load1 = info["load_average_start"][0]
    if load1 > 0.5:
        note = (
            f"machine was not idle at the start (1-min load average {load1:.2f} on "
            f"{info['nproc']} cores): timings are distorted"
        )
        log("WARNING: " + note)
        return note
    return None


# -- numbers -------------------------------------------------------------------------------


class Timer:
    """Wall time of a block: `with Timer() as t: ...; t.seconds`."""

    def __enter__(self) -> Timer:
        self.start = time.monotonic()
        self.seconds = math.nan
        return self

    def __exit__(self, *exc) -> None:
        self.seconds = time.monotonic() - self.start


def median(values: Sequence[float]) -> float:
    finite = [v for v in values if v is not None and math.isfinite(v)]
    return statistics.median(finite) if finite else math.nan


def spread(values: Sequence[float]) -> tuple[float, float]:
    finite = [v for v in values if v is not None and math.isfinite(v)]
    return (min(finite), max(finite)) if finite else (math.nan, math.nan)


def fmt(value, digits: int = 3) -> str:
    """Compact cell text: numbers with `digits` significant digits, None/NaN as '-'."""
    if value is None:
        return "-"
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        if not math.isfinite(value):
            return "-"
        if value != 0 and (abs(value) >= 10 ** (digits + 3) or abs(value) < 1e-3):
            return f"{value:.{digits - 1}e}"
        return f"{value:.{digits}g}" if abs(value) < 10**digits else f"{value:.0f}"
    return str(value)


def table(rows: list[dict], columns: Sequence[str] | None = None) -> str:
    """A markdown table (also readable as plain text)."""
    if not rows:
        return "(no rows)"
    columns = list(columns or rows[0].keys())
    cells = [[fmt(row.get(column)) for column in columns] for row in rows]
    widths = [max(len(c), *(len(r[i]) for r in cells)) for i, c in enumerate(columns)]
    line = lambda items: "| " + " | ".join(  # noqa: E731
        item.ljust(width) for item, width in zip(items, widths, strict=True)
    ) + " |"
    out = [line(columns), "|" + "|".join("-" * (w + 2) for w in widths) + "|"]
    out += [line(r) for r in cells]
    return "\n".join(out)


def process_seconds(result: dict) -> float:
    """Wall time of a test's YADE processes: every attempt when the runner retried."""
    attempts = result.get("attempts") or []
    if attempts:
        return float(sum(a.get("wall_time_s") or 0.0 for a in attempts))
    return float(result.get("wall_time_s") or 0.0)


def sample_runs(store: RunStore) -> list[dict]:
    """The sample preparations of a run store, with the wall time of each.

    Taken from the result when it records one, else from the file times: the script is
    written just before YADE starts and the result just after it exits.
    """
    runs = []
    for directory, result in store.results(StoreKind.SAMPLES):
        seconds = result.get("wall_time_s")
        script = directory / SCRIPT_FILE
        if seconds is None and script.exists():
            seconds = (directory / RESULT_FILE).stat().st_mtime - script.stat().st_mtime
        runs.append({"key": directory.name, "status": result.get("status"),
                     "wall_time_s": seconds})
    return runs


def to_json(payload: dict) -> str:
    """Strict JSON of a report: NaN and infinity as null (json_safe), and anything else JSON
    has no type for (a path) as its text."""
    return json.dumps(json_safe(payload), indent=2, allow_nan=False, default=str) + "\n"


# -- reports -------------------------------------------------------------------------------


class Report:
    """Collects sections (tables and text), prints them, and writes NAME.json and NAME.md."""

    def __init__(self, name: str, title: str, args: argparse.Namespace, info: dict):
        self.name, self.title, self.args, self.info = name, title, args, info
        self.sections: list[tuple[str, str]] = []
        self.notes: list[str] = []
        self.start = time.monotonic()
        note = warn_if_loaded(info)
        if note:
            self.notes.append(note)
        if args.quick:
            self.notes.append(
                "QUICK MODE (smoke test with the smallest settings): these numbers prove the "
                "benchmark runs end to end; they are not a measurement"
            )

    def note(self, text: str) -> None:
        self.notes.append(text)
        log(text)

    def add(self, heading: str, body: str) -> None:
        self.sections.append((heading, body))
        print(f"\n## {heading}\n\n{body}\n", flush=True)

    def save(self, data: dict) -> tuple[Path, Path]:
        self.info["load_average_end"] = list(os.getloadavg())
        payload = {
            "benchmark": self.name,
            "mode": "quick" if self.args.quick else "full",
            "command": command_line(),
            "interpreter": sys.executable,
            "machine": self.info,
            "benchmark_wall_time_s": time.monotonic() - self.start,
            "notes": self.notes,
            **data,
        }
        directory = self.args.results_dir
        directory.mkdir(parents=True, exist_ok=True)
        json_path = directory / f"{self.name}.json"
        json_path.write_text(to_json(payload))
        md_path = directory / f"{self.name}.md"
        md_path.write_text(self.markdown(payload))
        log(f"wrote {json_path} and {md_path}")
        return json_path, md_path

    def markdown(self, payload: dict) -> str:
        info = self.info
        lines = [
            f"# {self.title}",
            "",
            f"- mode: **{payload['mode']}**",
            f"- command: `{payload['command']}`",
            f"- machine: {info['nproc']} cores ({info['cpu_model']}), YADE "
            f"{info['yade_version']}, Python {info['python']}, {info['platform']}",
            f"- load average at start / end: {_loads(info['load_average_start'])} / "
            f"{_loads(info['load_average_end'])}",
            f"- git commit: {info['git_commit']}{' (dirty tree)' if info['git_dirty'] else ''}",
            f"- date (UTC): {info['date_utc']}",
            f"- benchmark wall time: {payload['benchmark_wall_time_s']:.0f} s",
        ]
        for note in self.notes:
            lines += ["", f"> **Note:** {note}"]
        for heading, body in self.sections:
            lines += ["", f"## {heading}", "", body]
        return "\n".join(lines) + "\n"


def _loads(values: Sequence[float]) -> str:
    return ", ".join(f"{v:.2f}" for v in values)
