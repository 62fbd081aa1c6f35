"""The cost `yadecal init` estimates against the measured cost of the same scene (issue 44).

For each cell of --cells (a square box's side and height, m, given to init as --length
--width --height: a budget alone gives the smallest ASTM cell whatever its size, and so one
scene), `yadecal init` writes a config from campaigns/lab_example's lab sheet and sieve
table, the spheres at the sieve's own size as far as --particles allows; then the config's
pilot line (every normal stress x repeat, at the start point, as `calibrate --plan`
measures first) runs through `yadecal shear` on --jobs processes. The measured core-seconds
per test (the line's wall time x jobs / its tests) over the estimate's seconds per test is
reported per size, and the ratio's median and min-max over the sizes. Real YADE; the
default cells hold 1,853, 3,700 and 4,963 spheres, and the estimate puts their three lines
at about 2 h 35 min on 2 cores (init prints each one's; the first two are the ones measured):

    python3 -m benchmarks.init_cost [--cells 0.0101x0.0061,0.0127x0.0077,0.014x0.0085]
        [--particles 20000] [--jobs 2]
"""

from __future__ import annotations

import subprocess
import sys
import time
from pathlib import Path

from benchmarks import benchlib
from yadecal.calibration.init.init_config import Request, Written, initialise

ROOT = Path(__file__).resolve().parent.parent
LAB = ROOT / "campaigns" / "lab_example"
# side x height, m: the smallest ASTM cell of the sieve's 1 mm (init's own choice), then
# about twice and 2.7 times its volume, the proportions kept
CELLS = "0.0101x0.0061,0.0127x0.0077,0.014x0.0085"


def cells(text: str) -> list[tuple[float, float]]:
    """--cells: comma-separated SIDExHEIGHT, m."""
    return [tuple(float(v) for v in cell.split("x")) for cell in text.split(",")]


def write_config(side: float, height: float, budget: int, jobs: int, path: Path) -> Written:
    """init's config for the lab example in a square box of `side` x `height` m."""
    written = initialise(Request(LAB / "lab_tests.csv", LAB / "sieve.csv", "rectangular",
                                 {"length": side, "width": side, "height": height}, budget,
                                 jobs, None, path, 2600.0))
    path.write_text(written.text, encoding="utf-8")
    return written


def _measure(config: Path, out: Path, jobs: int) -> tuple[float, int]:
    """Wall time of the config's line and its tests."""
    start = time.monotonic()
    subprocess.run([sys.executable, "-m", "yadecal", "shear", str(config), "--out", str(out),
                    "--jobs", str(jobs)], check=True)
    wall = time.monotonic() - start
    tests = len((out / "tests.csv").read_text().strip().splitlines()) - 1
    return wall, tests


def main() -> None:
    p = benchlib.parser(__doc__.splitlines()[0])
    p.add_argument("--cells", default=CELLS, help="SIDExHEIGHT of each square box, m")
    p.add_argument("--particles", type=int, default=20_000,
                   help="init's budget: above every cell's count, so the sieve's own size")
    p.add_argument("--jobs", type=int, default=2)
    args = p.parse_args()
    sizes = cells(args.cells)[:1] if args.quick else cells(args.cells)
    info = benchlib.machine()
    rows = []
    with benchlib.workdir(args, "init_cost") as work:
        for side, height in sizes:
            name = f"{side * 1e3:g}x{height * 1e3:g}mm"
            config = work / f"init_{name}.toml"
            written = write_config(side, height, args.particles, args.jobs, config)
            wall, tests = _measure(config, work / f"line_{name}", args.jobs)
            measured = wall * args.jobs / tests
            rows.append({"cell_mm": name, "spheres": written.cost.count, "tests": tests,
                         "estimate_s": written.cost.seconds_per_test,
                         "measured_s": measured,
                         "ratio": measured / written.cost.seconds_per_test})
            _save(args, info, rows)  # after every size: an hour's run keeps what it measured


def _save(args, info: dict, rows: list[dict]) -> None:
    report = benchlib.Report("init_cost", "init's cost estimate against a measured line",
                             args, info)
    ratios = [row["ratio"] for row in rows]
    low, high = benchlib.spread(ratios)
    report.add("Seconds per test", benchlib.table(rows))
    report.add("Ratio measured / estimate",
               f"median {benchlib.median(ratios):.2f}, min-max {low:.2f}-{high:.2f}")
    report.save({"rows": rows})


if __name__ == "__main__":
    main()
