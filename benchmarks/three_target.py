"""The [target] of the three-parameter benchmark from its truth's failure line: the peak and
residual lines with their standard errors and covariance, and the bulk density at the lowest
normal stress with its standard error, in place of the base config's [target] (its last
section).

    python3 -m benchmarks.three_target TRUTH/failure_line.json BASE.toml OUT.toml

Tolerances: 1 deg on each angle, 15% of each c (at least 500 Pa), and 1% of the density (at
least twice its standard error): what a lab would accept of a simulated material.
"""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path

from yadecal.estimate import phi_error_deg

PHI_TOL_DEG = 1.0
C_TOL_SHARE, C_TOL_FLOOR_PA = 0.15, 500.0
DENSITY_TOL_SHARE = 0.01


def _line_keys(fit: dict, prefix: str) -> dict[str, float]:
    """phi, c, their errors, covariance and tolerances of one fitted line, as [target] keys."""
    phi_cov = phi_error_deg(fit["slope"], fit["slope_c_cov"])
    return {
        f"{prefix}phi_deg": fit["phi_deg"], f"{prefix}c_pa": max(fit["c_pa"], 0.0),
        f"{prefix}phi_tol_deg": PHI_TOL_DEG,
        f"{prefix}c_tol_pa": max(C_TOL_SHARE * abs(fit["c_pa"]), C_TOL_FLOOR_PA),
        f"{prefix}phi_se_deg": fit["phi_se_deg"], f"{prefix}c_se_pa": fit["c_se_pa"],
        f"{prefix}phi_c_cov_deg_pa": max(-fit["phi_se_deg"] * fit["c_se_pa"],
                                         min(phi_cov, fit["phi_se_deg"] * fit["c_se_pa"])),
    }


def target_keys(line: dict) -> dict[str, float]:
    """The [target] keys of a truth's failure_line.json."""
    keys = _line_keys(line["peak"], "") | _line_keys(line["residual"], "residual_")
    by_stress = line["bulk_density_kg_m3"]
    lowest = min(by_stress, key=float)
    density = by_stress[lowest]
    se = density["sd"] / math.sqrt(density["n"]) if density["sd"] is not None else 0.0
    return keys | {
        "bulk_density_kg_m3": density["mean"],
        "bulk_density_tol_kg_m3": max(DENSITY_TOL_SHARE * density["mean"], 2.0 * se),
        "bulk_density_se_kg_m3": se,
        "bulk_density_normal_stress_pa": float(lowest),
    }


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("line", type=Path, help="the truth's failure_line.json")
    parser.add_argument("base", type=Path, help="the calibration config without [target]")
    parser.add_argument("out", type=Path, help="the calibration config to write")
    args = parser.parse_args(argv)
    keys = target_keys(json.loads(args.line.read_text()))
    base = args.base.read_text()
    at = base.find("\n[target]\n")
    if at < 0 or "\n[" in base[at + 1:]:
        parser.error(f"{args.base}: expected [target] as its last section")
    head = base[:at]
    section = "\n[target]\n" + "".join(f"{key} = {value!r}\n" for key, value in keys.items())
    args.out.write_text(head + section)
    print(f"wrote {args.out}: " + ", ".join(f"{k} = {v:.4g}" for k, v in keys.items()))


if __name__ == "__main__":
    main()
