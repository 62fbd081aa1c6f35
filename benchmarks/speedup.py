"""Wall time of `yadecal shear` at an older commit against this checkout, pair by pair.

Issue 13's yardstick. Both versions run the same command on the same config and seeds, in
turn (old, new, old, new, ...), each in a fresh output directory, so a drift of the
machine's speed hits both alike:

- `single`: `yadecal shear CONFIG --normal-stress S` (one test: preparation, consolidation,
  shear), `--pairs` times;
- `line`: `yadecal shear CONFIG` with `shear.repeats = 2` (every normal stress x 2 seeds),
  once per version (--line-pairs).

The old version runs from a git worktree of `--old` (default: main before issue 13). Both
use `--jobs` YADE processes (default: the number of cores). Reports every run's wall time
and peak shear stress, the median of the old/new ratios, and the peaks' differences
against the seed-to-seed standard deviation of the line. Results are written after every
run.

    python3 -m benchmarks.speedup [--old REV] [--config campaigns/astm.toml] [--pairs 2]
"""

from __future__ import annotations

import os
import subprocess
import sys
import tempfile
import tomllib
from pathlib import Path

from benchmarks import benchlib
from benchmarks.benchlib import Timer, log, median
from yadecal.sim.store import RESULT_FILE, read_json
from yadecal.testing.config_files import write_toml

NAME = "speedup"
OLD = "f259fcd"  # main when issue 13 was taken up


def main() -> None:
    p = benchlib.parser(__doc__.split("\n")[0])
    p.add_argument("--old", default=OLD, help=f"git revision to compare with [default: {OLD}]")
    p.add_argument("--config", type=Path, default=benchlib.CAMPAIGNS / "astm.toml")
    p.add_argument("--pairs", type=int, default=2, help="pairs of single-test runs")
    p.add_argument("--line-pairs", type=int, default=1, help="pairs of failure-line runs")
    p.add_argument("--jobs", type=int, default=os.cpu_count() or 1)
    args = p.parse_args()
    if args.quick:
        args.config, args.pairs, args.line_pairs = benchlib.TINY, 1, 0

    data = tomllib.loads(args.config.read_text())
    stresses = sorted(data["shear"]["normal_stresses"])
    sigma = stresses[len(stresses) // 2]
    info = benchlib.machine()
    report = benchlib.Report(NAME, "yadecal shear: an older commit against this checkout",
                             args, info)
    runs: list[dict] = []
    with benchlib.workdir(args, NAME) as work, _worktree(args.old) as old_root:
        data["shear"]["repeats"] = 2
        line_config = write_toml(work / "line.toml", data)
        plan = [("single", ["--normal-stress", repr(sigma)], args.config)] * args.pairs
        plan += [("line", [], line_config)] * args.line_pairs
        for number, (kind, extra, config) in enumerate(plan):
            for version, root in (("old", old_root), ("new", benchlib.ROOT)):
                out = work / f"{kind}-{number}-{version}"
                log(f"{kind} {number + 1}: {version} ({root})")
                runs.append(_run(kind, version, root, config, extra, out, args.jobs))
                _publish(report, runs, args, sigma)


def _run(kind, version, root, config, extra, out, jobs) -> dict:
    """One `yadecal shear` of one version, timed from outside; its peaks from its outputs."""
    env = dict(os.environ, PYTHONPATH=str(root))
    argv = [sys.executable, "-m", "yadecal", "shear", str(config), "--out", str(out),
            "--jobs", str(jobs), *extra]
    with Timer() as timer:
        done = subprocess.run(argv, env=env, cwd=root, capture_output=True, text=True)
    row = {"kind": kind, "version": version, "wall_s": timer.seconds,
           "exit_code": done.returncode}
    if kind == "single" and (out / RESULT_FILE).exists():  # the test's result, copied
        result = read_json(out / RESULT_FILE)
        row["peaks_pa"] = [result.get("peak_shear_stress_pa")]
    elif (out / "tests.csv").exists():
        import pandas as pd

        tests = pd.read_csv(out / "tests.csv").sort_values(["normal_stress_pa", "seed"])
        row["peaks_pa"] = tests["peak_shear_stress_pa"].tolist()
        row["normal_stresses_pa"] = tests["normal_stress_pa"].tolist()
        row["seeds"] = tests["seed"].tolist()
    if done.returncode != 0:
        row["stderr_tail"] = done.stderr[-2000:]
    log(f"  {row['wall_s']:.1f} s, exit {done.returncode}, peaks {row.get('peaks_pa')}")
    return row


def _publish(report, runs, args, sigma) -> None:
    report.sections.clear()
    report.add("Runs", benchlib.table(runs, ["kind", "version", "wall_s", "exit_code"]))
    ratios = []
    for kind in ("single", "line"):
        old = [r for r in runs if r["kind"] == kind and r["version"] == "old"]
        new = [r for r in runs if r["kind"] == kind and r["version"] == "new"]
        pairs = list(zip(old, new, strict=False))
        if pairs:
            each = [o["wall_s"] / n["wall_s"] for o, n in pairs]
            ratios.append({"kind": kind, "pairs": len(pairs), "old_median_s":
                           median([o["wall_s"] for o, _ in pairs]), "new_median_s":
                           median([n["wall_s"] for _, n in pairs]),
                           "speedup_median": median(each), "speedup_min": min(each),
                           "speedup_max": max(each)})
    report.add("Speed-up (old wall time / new, pair by pair)", benchlib.table(ratios))
    report.add("Peaks of the same seeds", _peaks(runs))
    report.save({"old": args.old, "config": str(args.config), "normal_stress_pa": sigma,
                 "runs": runs, "speedups": ratios})


def _peaks(runs) -> str:
    """Old minus new peak of each test, against the seed-to-seed spread of the line."""
    lines = [r for r in runs if r["kind"] == "line" and r.get("peaks_pa")]
    old = [r for r in lines if r["version"] == "old"]
    new = [r for r in lines if r["version"] == "new"]
    if not (old and new) or len(old[0]["peaks_pa"]) != len(new[0]["peaks_pa"]):
        singles = [(r["version"], r.get("peaks_pa")) for r in runs if r["kind"] == "single"]
        return f"single tests (version, peak Pa): {singles}"
    rows, spreads = [], []
    a, b = old[0], new[0]
    for i, sigma in enumerate(a["normal_stresses_pa"]):
        rows.append({"normal_stress_pa": sigma, "seed": a["seeds"][i],
                     "old_peak_pa": a["peaks_pa"][i], "new_peak_pa": b["peaks_pa"][i],
                     "new_minus_old_pa": b["peaks_pa"][i] - a["peaks_pa"][i]})
    for version in (a, b):  # seed-to-seed: half the squared difference of the two seeds
        by_sigma: dict[float, list[float]] = {}
        for sigma, peak in zip(version["normal_stresses_pa"], version["peaks_pa"], strict=True):
            by_sigma.setdefault(sigma, []).append(peak)
        spreads += [(p[0] - p[1]) ** 2 / 2 for p in by_sigma.values() if len(p) == 2]
    sd = (sum(spreads) / len(spreads)) ** 0.5 if spreads else float("nan")
    diffs = [r["new_minus_old_pa"] for r in rows]
    mean = sum(diffs) / len(diffs)
    return (benchlib.table(rows) + f"\n\nmean new - old: {mean:.0f} Pa over {len(diffs)} tests; "
            f"seed-to-seed standard deviation of one test (pooled over both versions): "
            f"{sd:.0f} Pa, so the mean difference is {mean / (sd / len(diffs) ** 0.5):.2f} "
            "standard errors.")


class _worktree:
    """A temporary git worktree of `rev`, importable as a package like this checkout."""

    def __init__(self, rev: str):
        self.rev = rev
        self.path = Path(tempfile.mkdtemp(prefix="yadecal-old-")) / "tree"

    def __enter__(self) -> Path:
        subprocess.run(["git", "worktree", "add", "--detach", str(self.path), self.rev],
                       cwd=benchlib.ROOT, check=True, capture_output=True)
        # the package maps yadecal.templates to templates/ through pyproject; a checkout on
        # PYTHONPATH needs the link instead
        (self.path / "yadecal" / "templates").symlink_to("../templates")
        return self.path

    def __exit__(self, *exc) -> None:
        subprocess.run(["git", "worktree", "remove", "--force", str(self.path)],
                       cwd=benchlib.ROOT, capture_output=True)


if __name__ == "__main__":
    main()
