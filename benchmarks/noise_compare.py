"""Two calibration_noise result files compared with intervals, so a claimed saving is tested.

The runs are paired by start and noise seed (the same double and noise in both), so the ratio
of the median tests gets a paired bootstrap interval; each median an order-statistic interval;
each rate (CONVERGED, true line in tolerance, interval coverage) a Wilson interval.

    python3 -m benchmarks.noise_compare BEFORE.json AFTER.json [--name NAME]
"""

from __future__ import annotations

import argparse
import json
import math
import statistics
import sys
from pathlib import Path

import numpy as np
from scipy.stats import binom

RESULTS = Path(__file__).resolve().parent / "results"
BOOTSTRAP = 10_000
Z95 = 1.959964


def median_interval(values: list[float]) -> tuple[float, float]:
    """Distribution-free 95% interval of the median: the order statistics whose ranks the
    binomial(n, 1/2) puts 2.5% outside on each side."""
    ordered = sorted(values)
    n = len(ordered)
    low = int(binom.ppf(0.025, n, 0.5))
    high = n - 1 - low
    return float(ordered[max(low - 1, 0)]), float(ordered[min(high + 1, n - 1)])


def wilson(hits: int, n: int) -> tuple[float, float]:
    """95% interval of a rate that stays inside [0, 1] at 0 or n hits."""
    p = hits / n
    centre = (p + Z95**2 / (2 * n)) / (1 + Z95**2 / n)
    half = Z95 * math.sqrt(p * (1 - p) / n + Z95**2 / (4 * n**2)) / (1 + Z95**2 / n)
    return centre - half, centre + half


def ratio_interval(before: list[float], after: list[float], seed: int = 1):
    """Median(after) / median(before) with a paired bootstrap 95% percentile interval."""
    b, a = np.array(before), np.array(after)
    rng = np.random.default_rng(seed)
    picks = rng.integers(0, len(b), size=(BOOTSTRAP, len(b)))
    ratios = np.median(a[picks], axis=1) / np.median(b[picks], axis=1)
    return float(np.median(a) / np.median(b)), *np.percentile(ratios, [2.5, 97.5]).tolist()


def _paired(before: list[dict], after: list[dict]) -> list[tuple[dict, dict]]:
    keyed = {(r["start"], r["seed"]): r for r in after}
    pairs = [(r, keyed[key]) for r in before if (key := (r["start"], r["seed"])) in keyed]
    if not pairs:
        raise SystemExit("the two files share no (start, seed) run")
    return pairs


RATES = (
    ("CONVERGED", lambda r: r["status"] == "CONVERGED"),
    ("true line in tolerance", lambda r: r["true_line_within_tolerance"]),
    ("friction CI covers", lambda r: r["covered"]["friction_deg"]),
    ("cohesion CI covers", lambda r: r["covered"]["cohesion"]),
)


def report(before: list[dict], after: list[dict], names: tuple[str, str]) -> str:
    pairs = _paired(before, after)
    n = len(pairs)
    lines = [f"{n} runs paired by start and seed", "",
             f"| | {names[0]} | {names[1]} |", "|---|---|---|"]
    columns = [[p[0] for p in pairs], [p[1] for p in pairs]]
    for label, rows in (("median tests, all runs", None), ("median tests, CONVERGED runs", 1)):
        cells = []
        for runs in columns:
            tests = [r["tests"] for r in runs if rows is None or r["status"] == "CONVERGED"]
            low, high = median_interval(tests)
            cells.append(f"{statistics.median(tests):g} [{low:g}, {high:g}]")
        lines.append(f"| {label} (95% order-statistic interval) | {cells[0]} | {cells[1]} |")
    for label, hit in RATES:
        cells = []
        for runs in columns:
            hits = sum(bool(hit(r)) for r in runs)
            low, high = wilson(hits, n)
            cells.append(f"{hits}/{n} [{low:.2f}, {high:.2f}]")
        lines.append(f"| {label} (95% Wilson) | {cells[0]} | {cells[1]} |")
    tests = [[r["tests"] for r in runs] for runs in columns]
    ratio, low, high = ratio_interval(*tests)
    lines += ["", f"median tests {names[1]} / {names[0]}: {ratio:.3f} "
              f"(95% paired bootstrap interval [{low:.3f}, {high:.3f}], {BOOTSTRAP} resamples)"]
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("before", type=Path)
    parser.add_argument("after", type=Path)
    parser.add_argument("--name", default="", help="write results/NAME.md too")
    args = parser.parse_args()
    runs = [json.loads(path.read_text())["runs"] for path in (args.before, args.after)]
    text = report(*runs, names=(args.before.stem, args.after.stem))
    print(text)
    if args.name:
        command = "python3 -m benchmarks.noise_compare " + " ".join(sys.argv[1:])
        (RESULTS / f"{args.name}.md").write_text(f"`{command}`\n\n{text}\n")


if __name__ == "__main__":
    main()
