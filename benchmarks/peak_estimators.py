"""Which peak estimator has the smallest test-to-test spread (issue 14, item 7).

Repeats (different packing seeds) at each normal stress of one parameter point: every
estimator of yadecal/sim/peak.py is applied to the same force logs, and its spread across seeds
is compared. The spread is the pooled relative standard deviation (sd / mean at each normal
stress, pooled over the stresses), with a 90% bootstrap interval over seeds, and the
standard error of phi of the failure line fitted to every test.

    python3 -m benchmarks.peak_estimators --from DIR   # a `yadecal shear` output with repeats
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from benchmarks import benchlib
from yadecal.line.fitting import fit_failure_line
from yadecal.sim.analysis import read_force_log
from yadecal.sim.peak import ESTIMATORS
from yadecal.sim.store import RunStore, StoreKind, read_json

NAME = "peak_estimators"
BOOTSTRAP = 2000
WINDOWS = (0.05, 0.1, 0.25, 0.5, 1.0)  # travel windows of the smoothed estimators, diameters


def tests_of(directory: Path) -> list[dict]:
    """Every successful test of DIR's run store with its force log and mean diameter."""
    tests = []
    for run_dir, result in RunStore.of_output(directory).results(StoreKind.TESTS):
        if result.get("status") != "ok":
            continue
        scene = read_json(run_dir / "scene.json")
        log = read_force_log(run_dir / "force_log.csv")
        tests.append({"result": result, "log": log, "diameter": scene["mean_diameter_m"]})
    return tests


def variants() -> dict[str, tuple]:
    """Every estimator, the smoothed ones at every window."""
    found = {}
    for name, estimator in ESTIMATORS.items():
        windows = (None,) if name == "largest_row" else WINDOWS
        for window in windows:
            label = name if window is None else f"{name} ({window:g} d)"
            found[label] = (estimator, window)
    return found


def estimates(tests: list[dict]) -> dict[str, list[tuple[float, int, float]]]:
    """(sigma, seed, strength) of every test, per estimator."""
    found: dict[str, list[tuple[float, int, float]]] = {name: [] for name in variants()}
    for test in tests:
        log, result = test["log"], test["result"]
        columns = [log[c].to_numpy(dtype=float) for c in (
            "shear_displacement_m", "shear_stress_pa", "normal_stress_pa")]
        sigma = result["normal_stress_pa"]
        for name, (estimator, window) in variants().items():
            strength, _ = estimator(*columns, sigma, test["diameter"], window=window)
            found[name].append((sigma, result["seed"], strength))
    return found


def pooled_relative_sd(rows: list[tuple[float, int, float]]) -> float:
    groups: dict[float, list[float]] = {}
    for sigma, _, strength in rows:
        groups.setdefault(sigma, []).append(strength)
    variances = [np.var(v, ddof=1) / np.mean(v) ** 2 for v in groups.values() if len(v) > 1]
    return float(np.sqrt(np.mean(variances)))


def bootstrap_interval(rows, rng) -> tuple[float, float]:
    """Resample the seeds within each normal stress."""
    groups: dict[float, list] = {}
    for row in rows:
        groups.setdefault(row[0], []).append(row)
    values = []
    for _ in range(BOOTSTRAP):
        sample = [g[i] for g in groups.values() for i in rng.integers(0, len(g), len(g))]
        values.append(pooled_relative_sd(sample))
    return float(np.percentile(values, 5)), float(np.percentile(values, 95))


def main() -> None:
    p = benchlib.parser(__doc__.split("\n")[0])
    p.add_argument("--from", dest="source", type=Path, required=True,
                   help="a `yadecal shear` output directory whose line has repeats")
    args = p.parse_args()
    info = benchlib.machine()
    report = benchlib.Report(NAME, "Peak estimators: test-to-test spread on repeats", args, info)
    tests = tests_of(args.source)
    if len(tests) < 4:
        raise SystemExit(f"{args.source}: need at least 4 successful tests, found {len(tests)}")
    rng = np.random.default_rng(1)
    rows = []
    for name, found in estimates(tests).items():
        sigma = np.array([r[0] for r in found])
        tau = np.array([r[2] for r in found])
        fit = fit_failure_line(sigma, tau)
        lo, hi = bootstrap_interval(found, rng)
        rows.append({
            "estimator": name,
            "pooled_relative_sd": pooled_relative_sd(found),
            "relative_sd_90ci": f"[{lo:.3f}, {hi:.3f}]",
            "upper": hi,
            "phi_deg": fit.phi_deg,
            "phi_se_deg": fit.phi_se_deg,
            "c_pa": fit.c_pa,
            "c_se_pa": fit.c_se_pa,
        })
    stresses = sorted({t["result"]["normal_stress_pa"] for t in tests})
    report.add("Source", f"{len(tests)} successful tests from {args.source}, normal stresses "
                         f"{stresses} Pa")
    report.add("Spread per estimator", benchlib.table(rows, [
        "estimator", "pooled_relative_sd", "relative_sd_90ci", "phi_deg", "phi_se_deg", "c_pa",
        "c_se_pa"]))
    best = min(rows, key=lambda r: r["pooled_relative_sd"])
    baseline = rows[0]  # largest_row, the estimator in use
    better = best["upper"] < baseline["pooled_relative_sd"]
    report.add("Decision", (
        f"smallest spread: {best['estimator']}, pooled relative sd "
        f"{best['pooled_relative_sd']:.3f} {best['relative_sd_90ci']}, against "
        f"{baseline['pooled_relative_sd']:.3f} for largest_row. "
        + ("Its 90% interval lies below largest_row's spread: switch to it."
           if better else
           "Its 90% interval contains largest_row's spread: no estimator is measurably "
           "less noisy, so largest_row stays (the spread is packing to packing, not stick-"
           "slip within a curve).")
    ))
    for row in rows:
        del row["upper"]
    report.save({"source": str(args.source), "n_tests": len(tests), "rows": rows,
                 "switch": better, "best": best["estimator"]})


if __name__ == "__main__":
    main()
