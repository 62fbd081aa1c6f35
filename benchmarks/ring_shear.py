"""The ring shear tester (annular cell) against the Jenike cell (circular cell), issue 43:

- **locus**: one cohesive material (friction 25 deg, cohesion 5e4 Pa, radius 1 mm +- 10%),
  each cell at ASTM proportions (10.5 largest diameters across the circle, or across the
  annulus's width; 6.2 high), the same pre-shear (30 kPa, the same steadiness test) and the
  same normal stresses (10, 20 kPa), `--seeds` seeds each, through `yadecal shear`. Per
  seed: the cost of its yield locus in core-seconds (the consolidation, the pre-shear, and
  each point's unloading and shear; the fill is apart) and its locus values; per cell the
  mean with a 95% t interval, and the annular cell's difference from the circular one.
- **hidden**: a hidden-target calibration of friction and cohesion on the annular cell
  (`--hidden-scene astm`, or `tiny`: campaigns/tiny_annular.toml's 480 spheres, a check of
  the calibrator and not of a material): the truth's locus (friction 25 deg, cohesion 5e4
  Pa, seeds from 101) is made by yadecal,
  its phi_lin, c, sigma_c and ffc with their standard errors become the target, and
  `yadecal calibrate` starts from friction 18 deg, cohesion 2e4 Pa on seeds from 1.

Every run goes into DIR/NAME (`--store DIR`, kept): a second run reuses every finished test,
and the calibration resumes from its journal, so the benchmark continues where it stopped;
the report is rewritten after each step.

    python3 -m benchmarks.ring_shear [--store DIR] [--seeds 3] [--parts locus,hidden]
        [--hidden-scene astm|tiny] [--hidden-seeds 2] [--budget 40]
"""

from __future__ import annotations

import json
import math
import statistics
import subprocess
import sys
import time
import tomllib
from pathlib import Path

from benchmarks import benchlib
from benchmarks.benchlib import log
from benchmarks.circular_cell import T95, mean_interval
from yadecal.testing.config_files import write_toml

NAME = "ring_shear"
RADIUS, FUZZ, FILL = 0.001, 0.1, 0.55
ACROSS, HIGH = 10.5, 6.2  # largest diameters across the circle (or the annulus), high
CORE = 0.004  # m, the annulus's inner diameter: a narrow core keeps the count down
MATERIAL = {"young": 5e7, "poisson": 0.3, "friction_deg": 25.0, "normal_cohesion": 5e4,
            "shear_cohesion": 5e4}
PROCEDURE = {"procedure": "jenike", "preshear_normal_stress": 30e3,
             "normal_stresses": [10e3, 20e3], "preshear_window": 0.002,
             "preshear_tolerance": 0.1, "displacement": 0.003, "velocity": 0.02,
             "damping": 0.4, "log_points": 60}
PRESHEAR_TRAVEL = {"circular": 0.008, "annular": 0.03}  # m: the circle's half span bounds it
LOCUS_VALUES = ("phi_lin_deg", "c_pa", "sigma_1_pa", "sigma_c_pa", "ffc", "phi_e_deg",
                "preshear_shear_stress_pa")


def cell_data(kind: str, seeds: int, seed: int = 1) -> dict:
    """The scene of `kind` ("circular" or "annular") at ASTM proportions, FILL solid."""
    largest = 2.0 * RADIUS * (1.0 + FUZZ)
    height = HIGH * largest
    if kind == "circular":
        box = {"shape": "circular", "diameter": ACROSS * largest, "height": height}
        area = math.pi * box["diameter"] ** 2 / 4.0
    else:
        outer = CORE + 2.0 * ACROSS * largest
        box = {"shape": "annular", "inner_diameter": CORE, "outer_diameter": outer,
               "height": height}
        area = math.pi * (outer**2 - CORE**2) / 4.0
    mean_volume = 4.0 / 3.0 * math.pi * RADIUS**3 * (1.0 + FUZZ**2)
    return {"box": box,
            "particles": {"count": round(FILL * area * height / mean_volume),
                          "radius": RADIUS, "radius_rel_fuzz": FUZZ, "density": 2600.0},
            "material": dict(MATERIAL), "walls": {"friction_deg": 0.0},
            "shear": PROCEDURE | {"repeats": seeds, "seed": seed,
                                  "preshear_displacement": PRESHEAR_TRAVEL[kind]}}


def _yadecal(*args: str) -> None:
    done = subprocess.run([sys.executable, "-m", "yadecal", *args], capture_output=True,
                          text=True)
    if done.returncode != 0:
        raise RuntimeError(f"yadecal {' '.join(args)} failed: {done.stderr[-2000:]}")


def seed_costs(out: Path) -> dict[int, dict]:
    """Per seed: core-seconds of its locus (consolidation and pre-shear once, each point's
    unloading and shear), its steps, and its points' count."""
    seeds: dict[int, dict] = {}
    for path in sorted((out / "runs" / "tests").glob("*/result.json")):
        result = json.loads(path.read_text())
        if result.get("status") != "ok":
            continue
        phases = result["phases"]
        seed = seeds.setdefault(result["seed"], {
            "core_s": phases["consolidate_s"] + phases["preshear_s"],
            "steps": phases["consolidate_steps"] + phases["preshear_steps"],
            "preshear_travel_m": phases["preshear"]["travel_m"], "points": 0,
            "particles": result["n_particles"]})
        seed["core_s"] += phases["unload_s"] + phases["shear_s"]
        seed["steps"] += phases["unload_steps"] + phases["shear_steps"]
        seed["points"] += 1
    return seeds


def locus_part(store: Path, seeds: int, jobs: int, report: dict) -> None:
    cells = {}
    for kind in ("circular", "annular"):
        config = write_toml(store / f"locus_{kind}.toml", cell_data(kind, seeds))
        out = store / f"locus_{kind}"
        tick = time.time()
        _yadecal("shear", str(config), "--out", str(out), "--jobs", str(jobs))
        locus = json.loads((out / "yield_locus.json").read_text())
        costs = seed_costs(out)
        per_seed = {row["seed"]: row for row in locus["per_seed"]}
        scene = cell_data(kind, seeds)
        found = {"box": scene["box"], "count": scene["particles"]["count"],
            "wall_s": time.time() - tick,
            "core_s_per_locus": mean_interval([c["core_s"] for c in costs.values()]),
            "core_s_per_million_particle_steps": mean_interval(
                [1e6 * c["core_s"] / (c["steps"] * c["particles"]) for c in costs.values()]),
            "preshear_travel_m": mean_interval(
                [c["preshear_travel_m"] for c in costs.values()]),
            "per_seed": {str(s): costs[s] | {k: per_seed[s][k] for k in LOCUS_VALUES
                                             if k in per_seed[s]} for s in costs}}
        for key in LOCUS_VALUES:
            values = [per_seed[s][key] for s in costs if per_seed[s].get(key) is not None]
            found[key] = mean_interval(values)
        cells[kind] = found
        log(f"{kind}: {found['core_s_per_locus'][0]:.0f} core-s per locus, sigma_c "
            f"{found['sigma_c_pa'][0]:.0f} Pa, ffc {found['ffc'][0]:.2f}")
        report["locus"] = cells
    for key in LOCUS_VALUES + ("core_s",):
        a, c = (_values(cells[kind], key) for kind in ("annular", "circular"))
        difference = statistics.fmean(a) - statistics.fmean(c)
        spread = (T95.get(len(a) + len(c) - 2, 1.96)
                  * math.sqrt(statistics.variance(a) / len(a) + statistics.variance(c) / len(c))
                  if min(len(a), len(c)) > 1 else math.nan)
        cells.setdefault("difference_annular_minus_circular", {})[key] = [
            difference, difference - spread, difference + spread]


def _values(cell: dict, key: str) -> list[float]:
    """One seed's value of `key` per seed of a cell's locus part."""
    return [row[key] for row in cell["per_seed"].values() if row.get(key) is not None]


def hidden_scene(scene: str, seeds: int, seed: int) -> dict:
    """The hidden-target calibration's scene: the locus part's ASTM annulus, or
    campaigns/tiny_annular.toml's 480 spheres with the same material and procedure (a check
    of the calibrator through the ring cell's noise, not a material's calibration)."""
    if scene == "astm":
        return cell_data("annular", seeds, seed)
    data = tomllib.loads((benchlib.CAMPAIGNS / "tiny_annular.toml").read_text())
    data["material"] |= MATERIAL
    data["shear"] |= PROCEDURE | {"repeats": seeds, "seed": seed, "displacement": 0.004,
                                  "preshear_displacement": 0.03, "preshear_window": 0.005,
                                  "preshear_tolerance": 0.25, "log_points": 50}
    return data


def hidden_part(store: Path, scene: str, seeds: int, jobs: int, budget: int,
                report: dict) -> None:
    truth_data = hidden_scene(scene, seeds, seed=101)
    truth_data["shear"] |= {"stop_after_peak": True}   # as the calibration's lines
    truth_config = write_toml(store / "hidden_truth.toml", truth_data)
    truth_out = store / "hidden_truth"
    _yadecal("shear", str(truth_config), "--out", str(truth_out), "--jobs", str(jobs))
    truth = json.loads((truth_out / "yield_locus.json").read_text())
    report["hidden"] = {"scene": scene, "seeds": seeds,
                        "truth_parameters": {"friction_deg": MATERIAL["friction_deg"],
                                             "cohesion": MATERIAL["normal_cohesion"]},
                        "truth_locus": {k: truth.get(k) for k in LOCUS_VALUES}}
    log(f"truth: sigma_c {truth['sigma_c_pa']:.0f} Pa, ffc {truth['ffc']:.2f}")
    data = hidden_scene(scene, seeds, seed=1)
    data["material"] |= {"friction_deg": 18.0, "normal_cohesion": 2e4, "shear_cohesion": 2e4}
    data["shear"] |= {"stop_after_peak": True}   # the peak locus only: shears stop early
    se = {k: truth.get(f"{k}_se") or 0.0 for k in ("phi_lin_deg", "c_pa", "sigma_c_pa", "ffc")}
    data["target"] = {
        "phi_deg": truth["phi_lin_deg"], "phi_tol_deg": 2.0, "phi_se_deg": se["phi_lin_deg"],
        "c_pa": truth["c_pa"], "c_tol_pa": max(0.2 * abs(truth["c_pa"]), 1000.0),
        "c_se_pa": se["c_pa"],
        "sigma_c_pa": truth["sigma_c_pa"], "sigma_c_tol_pa": 0.15 * truth["sigma_c_pa"],
        "sigma_c_se_pa": se["sigma_c_pa"],
        "ffc": truth["ffc"], "ffc_tol": 0.2 * truth["ffc"], "ffc_se": se["ffc"]}
    data["calibration"] = {"method": "joint", "max_simulations": budget, "parameters": {
        "friction_deg": {"start": 18.0, "min": 10.0, "max": 40.0},
        "cohesion": {"start": 2e4, "min": 0.0, "max": 2e5}}}
    config = write_toml(store / "hidden_calibration.toml", data)
    out = store / "hidden_calibration"
    done = subprocess.run([sys.executable, "-m", "yadecal", "calibrate", str(config), "--out",
                           str(out), "--jobs", str(jobs)], capture_output=True, text=True)
    found = json.loads((out / "calibration.json").read_text())
    report["hidden"] |= {"exit_code": done.returncode, "status": found.get("status"),
                         "n_simulations": found.get("n_simulations"),
                         "parameters": found.get("parameters"),
                         "identification": found.get("identification"),
                         "core_hours": found.get("core_hours"),
                         "holds_truth": {
                             name: row["interval"][0] <= truth_value <= row["interval"][1]
                             for name, truth_value in (("friction_deg", MATERIAL["friction_deg"]),
                                                       ("cohesion", MATERIAL["normal_cohesion"]))
                             for row in [found.get("identification", {}).get(
                                 "parameters", {}).get(name, {"interval": [math.nan] * 2})]}}
    log(f"calibration: {found.get('status')} after {found.get('n_simulations')} tests")


def main() -> None:
    p = benchlib.parser(__doc__.splitlines()[0])
    p.add_argument("--store", type=Path, default=Path("/tmp/yadecal-ring-shear"),
                   help="where the runs are kept, and reused by a second run")
    p.add_argument("--seeds", type=int, default=3, help="seeds per cell in the locus part")
    p.add_argument("--parts", default="locus,hidden", help="which parts, comma-separated")
    p.add_argument("--budget", type=int, default=40, help="the calibration's max_simulations")
    p.add_argument("--hidden-scene", choices=("astm", "tiny"), default="astm",
                   help="the hidden-target calibration's scene (tiny: 480 spheres, below "
                        "ASTM's proportions: a check of the calibrator, not of a material)")
    p.add_argument("--hidden-seeds", type=int, default=2, help="seeds of each line there")
    p.add_argument("--jobs", type=int, default=2)
    args = p.parse_args()
    if args.quick:
        args.seeds = 2
    args.store.mkdir(parents=True, exist_ok=True)
    found: dict = {}
    report = benchlib.Report(NAME, "The ring shear tester against the Jenike cell", args,
                             benchlib.machine())
    parts = args.parts.split(",")
    if "locus" in parts:
        locus_part(args.store, args.seeds, args.jobs, found)
        report.save(found)
    if "hidden" in parts:
        hidden_part(args.store, args.hidden_scene, args.hidden_seeds, args.jobs, args.budget,
                    found)
        report.save(found)
    report.add("results", "```json\n" + json.dumps(found, indent=1) + "\n```")
    report.save(found)


if __name__ == "__main__":
    main()
