"""How quasi-static the tiny test is, and how much faster it could shear.

Issue 7 item 5. For every test of campaigns/tiny.toml's failure line (one per normal
stress):

- the timestep used against YADE's critical one (result.json timestep_s /
  critical_timestep_s; shear.timestep_safety sets it);
- the inertial number I = shear rate x mean diameter x sqrt(density / sigma) against the
  quasi-static bound (1e-3 by default): I grows linearly with the shear velocity, so the
  largest velocity that keeps I <= bound is v x bound / I, and shear time scales with 1/v;
- the binding test (largest I, the lowest normal stress) sets the velocity for the line.

With `--from DIR` it reads the result.json files of an existing yadecal output
(DIR/runs/tests/*/result.json, or any result.json below DIR with an inertial number) and
runs nothing; the shear velocity of each test is read from its shear.py. Without it, it
runs the tiny failure line (--quick: only the lowest normal stress, 2 YADE processes).

    python3 -m benchmarks.quasistatic [--quick] [--from DIR]
"""

from __future__ import annotations

import ast
import re
from pathlib import Path

from benchmarks import benchlib
from benchmarks.benchlib import log
from yadecal.config import load_config
from yadecal.line.failure_line import run_failure_line
from yadecal.sim.executors import LocalExecutor
from yadecal.sim.runner import SCRIPT_FILE
from yadecal.sim.store import RESULT_FILE, RunStore, StoreKind, read_json

NAME = "quasistatic"
VELOCITY = re.compile(r"^VELOCITY = (.+?)\s*(#.*)?$", re.MULTILINE)


def collect(directory: Path) -> list[tuple[dict, Path]]:
    """Test results below an output directory, once per run key."""
    found, seen = [], set()
    runs = RunStore.of_output(directory).results(StoreKind.TESTS) or [
        (path.parent, read_json(path)) for path in sorted(directory.rglob(RESULT_FILE))]
    for run_dir, result in runs:
        if "inertial_number" not in result:
            continue  # a sample preparation, or a failed run without a scene
        key = result.get("key") or str(run_dir / RESULT_FILE)
        if key in seen:
            continue
        seen.add(key)
        found.append((result, run_dir))
    return found


def velocity_of(run_dir: Path) -> float | None:
    """The shear velocity rendered into the run's script, if the script is there."""
    try:
        match = VELOCITY.search((run_dir / SCRIPT_FILE).read_text())
    except OSError:
        return None
    return float(ast.literal_eval(match.group(1))) if match else None


def main() -> None:
    p = benchlib.parser(__doc__.split("\n")[0])
    p.add_argument("--from", dest="source", type=Path, default=None,
                   help="existing yadecal output directory to read instead of running")
    p.add_argument("--config", type=Path, default=benchlib.TINY,
                   help="scene to run without --from (and the velocity when a run's shear.py "
                        "is missing)")
    p.add_argument("--bound", type=float, default=1e-3, help="quasi-static inertial number")
    p.add_argument("--jobs", type=int, default=2)
    args = p.parse_args()

    config = load_config(args.config)
    info = benchlib.machine(config.yade.executable)
    report = benchlib.Report(NAME, "Quasi-static check of the tiny shear test", args, info)
    if args.source is not None:
        results = collect(args.source)
        origin = f"read from {args.source}"
        if not results:
            raise SystemExit(f"no test result.json with an inertial number below {args.source}")
        rows = _rows(results, config, args.bound)
    else:
        if args.quick:
            config = benchlib.with_shear(
                config, normal_stresses=[min(config.shear.normal_stresses)], repeats=1)
        origin = (f"ran {args.config.name} at normal stresses "
                  f"{list(config.shear.normal_stresses)} x {config.shear.repeats} repeats")
        log(origin)
        with benchlib.workdir(args, NAME) as work:
            line = run_failure_line(config, RunStore.of_output(work), LocalExecutor(args.jobs),
                                    title="quasistatic")
            results = [(r.result, r.run_dir) for r in line.records]
            rows = _rows(results, config, args.bound)
    report.add("Source", origin)

    rows.sort(key=lambda r: (r["normal_stress_pa"], r["seed"]))
    report.add("Per test", benchlib.table(rows, [
        "normal_stress_pa", "seed", "status", "timestep_s", "critical_timestep_s",
        "dt_over_critical", "inertial_number", "I_over_bound", "velocity_m_s",
        "max_velocity_m_s", "velocity_factor", "shear_s", "shear_s_at_max_velocity",
        "wall_time_s", "wall_time_s_at_max_velocity",
    ]))
    usable = [r for r in rows if r["inertial_number"]]
    if not usable:
        raise SystemExit("no test has an inertial number (did every test fail?)")
    line, text = _line(usable, args.bound)
    report.add("Failure line", text)
    report.note(
        "the shear time is scaled as 1/velocity (steps = travel / (v dt)); the servo speed "
        "limits follow the velocity (Protocol.for_config), so a faster test also consolidates "
        "with a faster lid: re-check the inertial number and the servo error after a change"
    )
    print("\n" + text)
    report.save({"source": origin, "rows": rows, "line": line})


def _line(usable: list[dict], bound: float) -> tuple[dict, str]:
    """The failure line's margins (its binding test sets one velocity for all), and a sentence."""
    binding = max(usable, key=lambda r: r["inertial_number"])
    line = {
        "bound": bound,
        "binding_normal_stress_pa": binding["normal_stress_pa"],
        "largest_inertial_number": binding["inertial_number"],
        "all_within_bound": all(r["inertial_number"] <= bound for r in usable),
        "max_velocity_m_s": min(r["max_velocity_m_s"] for r in usable),
        "velocity_m_s": binding["velocity_m_s"],
        "velocity_factor": min(r["velocity_factor"] for r in usable),
        "dt_over_critical": sorted({round(r["dt_over_critical"], 6) for r in usable
                                    if r["dt_over_critical"]}),
        "shear_s_total": sum(r["shear_s"] or 0.0 for r in usable),
    }
    # One velocity for the whole line: the binding test's largest quasi-static velocity.
    line["shear_s_total_at_max_velocity"] = sum(
        (r["shear_s"] or 0.0) * r["velocity_m_s"] / line["max_velocity_m_s"] for r in usable)
    text = (
        f"largest I = {line['largest_inertial_number']:.3g} at "
        f"{line['binding_normal_stress_pa']:g} Pa "
        f"({'within' if line['all_within_bound'] else 'ABOVE'} the bound {bound:g}); "
        f"the largest quasi-static velocity is {line['max_velocity_m_s']:.3g} m/s against "
        f"{line['velocity_m_s']:.3g} m/s used: " + (
            f"the test could shear **{line['velocity_factor']:.2f}x faster** "
            if line["velocity_factor"] >= 1 else
            f"the test shears **{1 / line['velocity_factor']:.2f}x too fast** to be quasi-static "
        ) +
        f"(shear phases {line['shear_s_total']:.1f} s -> "
        f"{line['shear_s_total_at_max_velocity']:.1f} s); timestep / critical = "
        f"{', '.join(f'{v:g}' for v in line['dt_over_critical'])}"
    )
    return line, text


def _rows(results: list[tuple[dict, Path]], config, bound: float) -> list[dict]:
    rows = []
    for result, run_dir in results:
        inertial = result.get("inertial_number")
        velocity = velocity_of(run_dir)
        if velocity is None:
            velocity = config.shear.velocity
            log(f"{run_dir}: no shear.py, taking the velocity {velocity:g} m/s of {config.source}")
        dt, critical = result.get("timestep_s"), result.get("critical_timestep_s")
        factor = bound / inertial if inertial else None
        phases = result.get("phases") or {}
        shear_s = phases.get("shear_s")
        wall = result.get("wall_time_s")
        rows.append({
            "normal_stress_pa": result["normal_stress_pa"],
            "seed": result.get("seed"),
            "status": result["status"],
            "timestep_s": dt,
            "critical_timestep_s": critical,
            "dt_over_critical": dt / critical if dt and critical else None,
            "inertial_number": inertial,
            "I_over_bound": inertial / bound if inertial else None,
            "velocity_m_s": velocity,
            "max_velocity_m_s": velocity * factor if factor else None,
            "velocity_factor": factor,
            "shear_s": shear_s,
            "shear_steps": phases.get("shear_steps"),
            "shear_s_at_max_velocity": shear_s / factor if shear_s and factor else None,
            "wall_time_s": wall,
            "wall_time_s_at_max_velocity": (wall - shear_s + shear_s / factor
                                            if wall and shear_s and factor else None),
            "run_dir": str(run_dir),
        })
    return rows


if __name__ == "__main__":
    main()
