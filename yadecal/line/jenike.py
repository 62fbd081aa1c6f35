"""The Jenike procedure's outputs from a finished line of tests: yield_locus.json, the yield
locus with its Mohr circles, and each seed's curve from pre-shear to failure.

A seed's tests share one pre-shear (runner: the "presheared" stage); a test retried at a
smaller timestep continues a pre-shear of its own, so a seed's pre-shear point is the one most
of its tests continue. The shear points are the tests' peaks, at their target normal stresses
as in the failure line's fit.
"""

from __future__ import annotations

from collections import Counter, defaultdict
from os import PathLike
from pathlib import Path

import pandas as pd

from yadecal.line.plots import KPA, MM, _save, plt, torque_axis
from yadecal.line.yield_locus import SeedLocus, YieldLocus, evaluate_yield_locus
from yadecal.line.yield_locus_plot import plot_yield_locus
from yadecal.sim.analysis import read_force_log
from yadecal.sim.runner import TestRecord
from yadecal.sim.store import write_json_atomic

MAX_CURVE_SEEDS = 3  # seeds drawn in the procedure figure; more hide each other


def seed_loci(records: list[TestRecord]) -> list[SeedLocus]:
    """One locus per seed from the successful tests, in seed order."""
    by_seed: dict[int, list[dict]] = defaultdict(list)
    for record in records:
        if record.ok:
            by_seed[record.result["seed"]].append(record.result)
    loci = []
    for seed in sorted(by_seed):
        results = sorted(by_seed[seed], key=lambda result: result["normal_stress_pa"])
        preshear = _common_preshear(results)
        loci.append(SeedLocus(
            preshear_sigma_pa=preshear["normal_stress_pa"],
            preshear_tau_pa=preshear["shear_stress_pa"],
            sigma_pa=tuple(result["normal_stress_pa"] for result in results),
            tau_pa=tuple(result["peak_shear_stress_pa"] for result in results),
            seed=seed,
        ))
    return loci


def _common_preshear(results: list[dict]) -> dict:
    """The pre-shear most of a seed's tests continue (the first of them on a tie)."""
    key = Counter(result["preshear"]["key"] for result in results).most_common(1)[0][0]
    return next(result["preshear"] for result in results if result["preshear"]["key"] == key)


def evaluate_records(records: list[TestRecord]) -> YieldLocus:
    """The yield locus of a line's tests; ValueError (saying why) when it has none."""
    loci = seed_loci(records)
    if not loci:
        raise ValueError("no successful test to evaluate")
    return evaluate_yield_locus(loci)


def write_outputs(records: list[TestRecord], out: Path) -> YieldLocus | None:
    """yield_locus.json (or its error), yield_locus.png and procedure_curves.png in `out`."""
    ok = [record for record in records if record.ok]
    if ok:
        plot_procedure_curves(ok, out / "procedure_curves.png")
    try:
        locus = evaluate_records(records)
    except ValueError as err:
        write_json_atomic(out / "yield_locus.json", {"error": str(err)})
        (out / "yield_locus.png").unlink(missing_ok=True)  # an earlier run's would mislead
        return None
    write_json_atomic(out / "yield_locus.json", locus.to_json())
    plot_yield_locus(locus, out / "yield_locus.png")
    return locus


def _preshear_log(record: TestRecord) -> pd.DataFrame:
    return read_force_log(record.run_dir / record.result["preshear"]["log_file"])


def plot_procedure_curves(records: list[TestRecord], path: str | PathLike[str]) -> None:
    """Shear stress against the ring's travel: each seed's pre-shear, then every test's shear
    to failure from where the pre-shear left the ring (after backing off to zero force)."""
    seeds = sorted({record.result["seed"] for record in records})[:MAX_CURVE_SEEDS]
    fig, axes = plt.subplots(1, len(seeds), figsize=(5 * len(seeds), 4), squeeze=False,
                             sharey=True)
    for ax, seed in zip(axes[0], seeds, strict=True):
        mine = sorted((r for r in records if r.result["seed"] == seed),
                      key=lambda r: r.result["normal_stress_pa"])
        preshear = _common_preshear([r.result for r in mine])
        log = _preshear_log(next(r for r in mine if r.result["preshear"] is preshear))
        ax.plot(log["shear_displacement_m"] * MM, log["shear_stress_pa"] * KPA, color="black",
                label=f"pre-shear at {preshear['normal_stress_pa'] * KPA:.3g} kPa")
        ax.axvspan((preshear["travel_m"] - preshear["window_m"]) * MM, preshear["travel_m"] * MM,
                   color="grey", alpha=0.2, label="steady window (pre-shear point)")
        for record in mine:
            failure = read_force_log(record.run_dir / "force_log.csv")
            shift = record.result["preshear"]["upper_shift_m"]  # its own, if retried
            ax.plot((failure["shear_displacement_m"] + shift) * MM,
                    failure["shear_stress_pa"] * KPA,
                    label=f"shear at {record.result['normal_stress_pa'] * KPA:.3g} kPa")
        ax.set_title(f"seed {seed}")
        ax.set_xlabel("ring travel [mm]")
        ax.grid(alpha=0.3)
        ax.legend(fontsize="x-small")
    axes[0][0].set_ylabel("shear stress [kPa]")
    torque_axis(axes[0][-1], log)
    fig.tight_layout()
    _save(fig, path)
