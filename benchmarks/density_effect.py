"""How far the bulk density carries a micro-parameter (issue 31's density study): the tests of
one scene at several values of it (friction, rolling_eta), each sample poured and consolidated
at that value, read at one normal stress. Per value: the mean density of its samples; between
neighbours: the effect per unit with its standard error from the pooled noise; the noise per
test with its 95% interval (chi-square of the pooled degrees of freedom).

    python3 -m benchmarks.density_effect 10=A/tests.csv 20=B/tests.csv 35=C/tests.csv \
        [--parameter friction_deg] [--normal-stress 10000] [--out OUT.md]
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

import numpy as np
import pandas as pd
from scipy import stats

from benchmarks.benchlib import table


def densities(path: Path, normal_stress: float) -> np.ndarray:
    tests = pd.read_csv(path)
    ok = tests[(tests["status"] == "ok") & (tests["normal_stress_pa"] == normal_stress)]
    return ok["bulk_density_kg_m3"].dropna().to_numpy(dtype=float)


def study(samples: dict[float, np.ndarray], parameter: str = "friction_deg"
          ) -> tuple[list[dict], list[dict], dict]:
    """Means per value, effects per unit between neighbours, and the pooled noise."""
    dof = sum(len(v) - 1 for v in samples.values())
    squares = sum(float(np.sum((v - v.mean()) ** 2)) for v in samples.values())
    noise = math.sqrt(squares / dof)
    low, high = (math.sqrt(squares / stats.chi2.ppf(q, dof)) for q in (0.975, 0.025))
    means = [{parameter: f, "tests": len(v), "mean_kg_m3": round(v.mean(), 1),
              "se_kg_m3": round(noise / math.sqrt(len(v)), 1)} for f, v in samples.items()]
    effects = []
    values = sorted(samples)
    for a, b in zip(values, values[1:], strict=False):
        change = samples[b].mean() - samples[a].mean()
        se = noise * math.sqrt(1 / len(samples[a]) + 1 / len(samples[b]))
        t = stats.t.ppf(0.975, dof)
        effects.append({"from": a, "to": b, "per_unit_kg_m3": round(change / (b - a), 2),
                        "se_per_unit": round(se / (b - a), 2),
                        "ci95_per_unit": f"[{(change - t * se) / (b - a):.2f}, "
                                         f"{(change + t * se) / (b - a):.2f}]",
                        "standard_errors": round(abs(change) / se, 1)})
    return means, effects, {"noise_kg_m3": noise, "ci95": (low, high), "dof": dof}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("points", nargs="+", help="VALUE=PATH/tests.csv")
    parser.add_argument("--parameter", default="friction_deg", help="the parameter varied")
    parser.add_argument("--normal-stress", type=float, default=10e3)
    parser.add_argument("--out", type=Path, required=True, help="the markdown file to write")
    args = parser.parse_args()
    samples = {}
    for point in args.points:
        value, _, path = point.partition("=")
        samples[float(value)] = densities(Path(path), args.normal_stress)
    means, effects, noise = study(samples, args.parameter)
    text = (f"# Bulk density against {args.parameter} at {args.normal_stress:g} Pa\n\n"
            f"Inputs: {', '.join(args.points)}\n\n" + table(means) + "\n\n" + table(effects)
            + f"\n\nNoise per test: {noise['noise_kg_m3']:.1f} kg/m3, 95% interval "
              f"[{noise['ci95'][0]:.1f}, {noise['ci95'][1]:.1f}] ({noise['dof']} dof)\n")
    args.out.write_text(text)
    print(text)


if __name__ == "__main__":
    main()
