"""Write a simulated failure line's tests as a lab sheet (target.lab_tests): the lab of a
hidden-target benchmark, with a header that says it was made by yadecal and at what.

    python3 -m benchmarks.lab_sheet DIR/tests.csv OUT.csv --made-by "friction_deg = 20, ..." \
        [--density]
"""

from __future__ import annotations

import argparse
from pathlib import Path

import pandas as pd


def lab_sheet(tests: pd.DataFrame, made_by: str, with_density: bool = False) -> str:
    """The successful tests as sample,normal_stress_pa,peak_shear_stress_pa rows (and each
    sample's bulk density after consolidation); a sample is a seed (one packing), as a lab's
    sample is one filling of the cell."""
    ok = tests[tests["status"] == "ok"].sort_values(["seed", "normal_stress_pa"])
    rows = pd.DataFrame({
        "sample": [f"seed {seed}" for seed in ok["seed"]],
        "normal_stress_pa": ok["normal_stress_pa"],
        "peak_shear_stress_pa": ok["peak_shear_stress_pa"].round(1),
    })
    if with_density:
        rows["bulk_density_kg_m3"] = ok["bulk_density_kg_m3"].round(2)
    header = (f"# Made by yadecal, not measured in a lab: {made_by}. "
              f"{len(rows)} tests of {len(tests)}.\n")
    return header + rows.to_csv(index=False)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("tests", type=Path, help="tests.csv of a `yadecal shear` line")
    parser.add_argument("out", type=Path, help="the lab sheet to write")
    parser.add_argument("--made-by", required=True, help="the config and values that made it")
    parser.add_argument("--density", action="store_true",
                        help="add the bulk_density_kg_m3 column")
    args = parser.parse_args()
    args.out.write_text(lab_sheet(pd.read_csv(args.tests), args.made_by, args.density))
    print(f"lab sheet in {args.out}")


if __name__ == "__main__":
    main()
