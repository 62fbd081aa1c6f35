"""Plot a method comparison (benchmarks/calibrators.py's report) to see how each method spent
its tests: the misfit of every evaluated line against the tests spent so far, and the points
it evaluated in the parameter plane beside the truth.

    python3 -m benchmarks.comparison_plot [benchmarks/results/calibrators_600.json]

Writes the PNG beside the report (NAME.png). One column per start point. The misfit is the
benchmark's score, max(|phi - phi_t| / phi_tol, |c - c_t| / c_tol) of a line's own fit: a
black-box method succeeds at the first line with a score of at most 1; yadecal decides on
its model of all tests instead, so its end is marked where it stopped, with its status.
"""

from __future__ import annotations

import math
from pathlib import Path

from matplotlib.figure import Figure

from benchmarks.comparison_table import load_report

COLOURS = {"yadecal": "tab:blue", "nelder-mead": "tab:orange", "cma": "tab:green",
           "grainlearning": "tab:purple"}


def plot(report: dict, path: Path) -> None:
    runs = report["runs"]
    starts = sorted({r["start"] for r in runs})
    if not starts:
        raise SystemExit("the report has no finished runs to plot yet")
    names = list(report["starts"][0])
    truth = report.get("truth") or {}
    figure = Figure(figsize=(4.5 * len(starts), 8), layout="constrained")
    axes = figure.subplots(2, len(starts), squeeze=False)
    for column, start in enumerate(starts):
        misfit, plane = axes[0][column], axes[1][column]
        for run in (r for r in runs if r["start"] == start):
            colour = COLOURS.get(run["method"], "tab:gray")
            trace = run["trace"]
            tests = [e["tests_so_far"] for e in trace]
            scores = [min(e["score"], 30.0) for e in trace]  # a failed fit scores 1000
            label = f"{run['method']}: {'success' if run['success'] else 'failure'}, " \
                    f"{run['tests']} tests"
            misfit.plot(tests, scores, "o-", color=colour, ms=3, lw=1, label=label)
            if run["method"] == "yadecal" and trace:
                status = run.get("yadecal_status", "")
                misfit.annotate(status, (tests[-1], scores[-1]), color=colour, fontsize=8,
                                xytext=(4, 6), textcoords="offset points")
            xs = [e["point"][names[0]] for e in trace]
            ys = [e["point"][names[1]] for e in trace]
            plane.plot(xs, ys, "o-", color=colour, ms=3, lw=0.8, alpha=0.8)
            final = run.get("final_parameters") or run.get("best_point")
            if final:
                plane.plot(final[names[0]], final[names[1]], "D", color=colour, ms=7,
                           mec="black")
        misfit.axhline(1.0, color="black", lw=0.8, ls="--")
        misfit.set_yscale("log")
        misfit.set_xlabel("shear tests spent")
        misfit.set_ylabel("line misfit [tolerances]")
        misfit.set_title(f"start {start}: " + ", ".join(
            f"{n}={v:.3g}" for n, v in report["starts"][start].items()), fontsize=9)
        misfit.legend(fontsize=7)
        if all(n in truth for n in names[:2]):
            plane.plot(truth[names[0]], truth[names[1]], "*", color="red", ms=14,
                       label="truth")
            plane.legend(fontsize=7)
        if _spans_decades(runs, names[1]):  # symlog: a point at 0 (no cohesion) stays in view
            smallest = min(e["point"][names[1]] for r in runs for e in r["trace"]
                           if e["point"][names[1]] > 0)
            plane.set_yscale("symlog", linthresh=smallest)
        plane.set_xlabel(names[0])
        plane.set_ylabel(names[1])
    figure.suptitle(f"{report['benchmark']}: {Path(report['config']).name}, "
                    f"{report['tests_per_line']} tests per line", fontsize=10)
    figure.savefig(path, dpi=110)


def _spans_decades(runs: list[dict], name: str) -> bool:
    values = [e["point"][name] for r in runs for e in r["trace"] if e["point"][name] > 0]
    return bool(values) and math.log10(max(values) / min(values)) >= 1.0


def main() -> None:
    report_path, report = load_report(__doc__.splitlines()[0])
    path = report_path.with_suffix(".png")
    plot(report, path)
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
