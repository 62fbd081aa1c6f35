"""Summarise a method comparison (benchmarks/calibrators.py's report) as the README's table,
and judge issue 14's goal on it: yadecal at most half the shear tests of the better
black-box method, at an equal or higher success rate.

    python3 -m benchmarks.comparison_table [benchmarks/results/calibrators_600.json]

A run that did not succeed has spent its budget without converging, so its tests to
converge are only known to exceed the budget: medians are taken with failures counted as
"more than the budget", and the goal is judged on those censored medians (a black-box
median above the budget B is met by a yadecal median of at most B / 2; a larger one is
"not shown", since the black-box's true median is unknown beyond B). Success rates carry
their exact (Clopper-Pearson) 95% interval: three starts say little, and the table says so.
With runs still to go, the goal is judged only if every way they could end (each a failure,
or a success after any whole number of failure lines up to its budget) gives the same verdict.
"""

from __future__ import annotations

import argparse
import itertools
import json
import math
from pathlib import Path

from scipy.stats import binomtest

from benchmarks.benchlib import RESULTS

BLACK_BOXES = ("nelder-mead", "cma", "grainlearning")


def _point(point: dict | None) -> str:
    if not point:
        return "-"
    return ", ".join(
        f"{v:.3g} deg" if name.endswith("_deg") else f"{v:.6g} Pa" if name == "cohesion"
        else f"{name}={v:.4g}" for name, v in point.items())


def _success(run: dict) -> str:
    if run["method"] == "yadecal":
        return run.get("yadecal_status") or ("success" if run["success"] else "failure")
    if run["success"]:
        return "reached"
    best = run.get("best_score")
    return f"not reached (best {best:.3g} tolerances)" if best is not None else "not reached"


def table(report: dict) -> str:
    """The README's per-run table, in the report's order (start by start)."""
    lines = [
        "| start | method | success | shear tests | first line within tolerance at | YADE "
        "hours of its tests | final point | truth in yadecal's 95% intervals |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for run in sorted(report["runs"], key=lambda r: r["start"]):
        start = f"{run['start']} ({_point(report['starts'][run['start']])})"
        first = run.get("tests_to_first_in_tolerance")
        hours = run.get("yade_test_hours")
        final = run.get("final_parameters") or run.get("best_point")
        inside = run.get("truth_in_interval") if run["method"] == "yadecal" else None
        lines.append(" | ".join([
            f"| {start}", run["method"], _success(run), str(run["tests"]),
            "-" if first is None else str(first),
            "-" if hours is None else f"{hours:.2f}", _point(final), inside or "-",
        ]) + " |")
    return "\n".join(lines)


def censored_median(runs: list[dict], budget: int) -> tuple[float, bool]:
    """Median tests to converge and whether it is censored (the true median is more than the
    value given): a failed run counts as more than the budget."""
    values = sorted(r["tests"] if r["success"] else math.inf for r in runs)
    if not values:
        return math.nan, False
    middle = len(values) // 2
    low = values[middle] if len(values) % 2 else values[middle - 1]
    high = values[middle]
    if math.isinf(high):
        return (budget if math.isinf(low) else (low + budget) / 2), True
    return (low + high) / 2, False


def success_rate(runs: list[dict]) -> tuple[int, int, float, float]:
    """Successes, runs and the exact 95% interval of the success rate."""
    k, n = sum(bool(r["success"]) for r in runs), len(runs)
    interval = binomtest(k, n).proportion_ci(0.95) if n else None
    return k, n, (interval.low if interval else math.nan), (interval.high if interval else
                                                            math.nan)


def _describe(method: str, runs: list[dict], budget: int) -> str:
    k, n, low, high = success_rate(runs)
    if not n:
        return f"{method}: no finished run yet"
    median, censored = censored_median(runs, budget)
    shown = f"more than {median:g}" if censored else f"{median:g}"
    return (f"{method}: {k} of {n} successful (95% interval {low:.0%} .. {high:.0%}), "
            f"median tests to converge {shown}")


def _successes(runs: list[dict]) -> int:
    return sum(bool(r["success"]) for r in runs)


def judge(by_method: dict[str, list[dict]], budget: int) -> tuple[str, str]:
    """("met", "not met" or "not shown", the sentence after "goal: ") for complete runs."""
    others = [m for m in by_method if m != "yadecal"]
    better = min(others, key=lambda m: (-_successes(by_method[m]),
                                        censored_median(by_method[m], budget)))
    ours, theirs = by_method["yadecal"], by_method[better]
    rate_ok = _successes(ours) >= _successes(theirs)
    (median, censored), (their_median, their_censored) = (
        censored_median(ours, budget), censored_median(theirs, budget))
    half = their_median / 2  # a censored median of theirs only makes the true half larger
    tests_ok = not censored and median <= half
    if rate_ok and not tests_ok and their_censored and not censored:
        met = "not shown"  # theirs is known only to exceed the budget: it may be > 2 x ours
    else:
        met = "met" if rate_ok and tests_ok else "not met"
    return met, (
        f"{met} against {better} (success rate {'equal or higher' if rate_ok else 'lower'};"
        f" yadecal's median {'more than ' if censored else ''}{median:g} tests against "
        f"{'more than ' if their_censored else ''}{half:g}, half of {better}'s median"
        + (f"; it would take {better}'s median above {2 * median:g}, a budget of at least that"
           " to show" if met == "not shown" else "") + ")")


#: Most outcome combinations of the runs to go that verdict() tries before it waits for them.
MOST_COMBINATIONS = 250_000


def outcomes_to_go(by_method, starts: int, budgets: dict[str, int], step: int):
    """Every way the missing runs could end: each a failure (its budget spent) or a success
    after step, 2 step, ... tests up to its budget; yields complete by_method dicts."""
    missing = [(m, s) for m in by_method for s in range(starts - len(by_method[m]))]
    choices = [[{"success": False, "tests": budgets[m]}]
               + [{"success": True, "tests": t} for t in range(step, budgets[m] + 1, step)]
               for m, _ in missing]
    for combination in itertools.product(*choices):
        complete = {m: list(runs) for m, runs in by_method.items()}
        for (m, _), run in zip(missing, combination, strict=True):
            complete[m].append(run)
        yield complete


def decided_early(by_method, starts: int, budgets: dict[str, int], step: int) -> str | None:
    """The goal's verdict if every way the missing runs could end gives the same one (then
    waiting for them cannot change it), else None. Also None when there are too many ways
    to try."""
    missing = sum(starts - len(runs) for runs in by_method.values())
    ways = math.prod(budgets[m] // step + 1 for m in by_method
                     for _ in range(starts - len(by_method[m])))
    if not missing or ways > MOST_COMBINATIONS:
        return None
    budget = max(budgets.values())
    verdicts = {judge(complete, budget)[0]
                for complete in outcomes_to_go(by_method, starts, budgets, step)}
    return verdicts.pop() if len(verdicts) == 1 else None


def verdict(report: dict) -> str:
    """Each method's success rate and median, and whether the goal is met, not met, or cannot
    be judged yet (runs missing that could still change it)."""
    runs, starts = report["runs"], len(report["starts"])
    budget = max(report["budgets"].values())
    methods = [m for m in report["budgets"] if m == "yadecal" or m in BLACK_BOXES]
    by_method = {m: [r for r in runs if r["method"] == m] for m in methods}
    lines = [_describe(m, by_method[m], report["budgets"][m]) for m in methods]
    if "yadecal" not in methods or len(methods) < 2:
        lines.append("goal: not judged, the comparison needs yadecal and a black-box method")
        return "\n".join(lines)
    missing = sum(starts - len(by_method[m]) for m in methods)
    if not missing:
        lines.append(f"goal: {judge(by_method, budget)[1]}")
        return "\n".join(lines)
    step = report.get("tests_per_line", 1)  # every method spends its tests line by line
    budgets = {m: report["budgets"][m] for m in methods}
    if early := decided_early(by_method, starts, budgets, step):
        lines.append(
            f"goal: {early}, whatever the {missing} of {starts * len(methods)} runs to go give"
            f" (each tried as a failure and as a success after every {step} tests up to its"
            " budget)")
    else:
        lines.append(f"goal: not judged yet, {missing} of {starts * len(methods)} runs to go")
    return "\n".join(lines)


def load_report(description: str) -> tuple[Path, dict]:
    """The report named on the command line (default: the 600-sphere comparison's), read."""
    parser = argparse.ArgumentParser(description=description)
    parser.add_argument("report", type=Path, nargs="?", default=RESULTS / "calibrators_600.json")
    args = parser.parse_args()
    if not args.report.exists():
        parser.error(f"{args.report}: no such report; run benchmarks.calibrators first")
    return args.report, json.loads(args.report.read_text())


def main() -> None:
    path, report = load_report(__doc__.splitlines()[0])
    if not report["runs"]:
        raise SystemExit(f"{path}: the report has no finished runs yet")
    print(table(report))
    print()
    print(verdict(report))


if __name__ == "__main__":
    main()
