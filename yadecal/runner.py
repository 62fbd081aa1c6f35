"""One shear test: render -> run directory -> YADE -> checks -> result.json.

The settled sample of one seed and one set of micro-parameters is prepared once (its own
content-addressed run) and loaded by every normal stress of that seed. A test that prepares
its own sample goes through the same save-and-load step, so both paths start the
consolidation from identical spheres.
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from yadecal.analysis import ForceLogError, read_force_log, summarize
from yadecal.config import Config
from yadecal.engine import YadeEngine, find_engine, run_script
from yadecal.scripts import render_shear_script
from yadecal.store import RESULT_FILE, RunStore, content_key, read_json, write_json_atomic

SCRIPT_FILE = "shear.py"
SAMPLE_FILE = "sample.json"
SERVO_TOLERANCE = 0.10  # a test whose normal stress strays further during shear is failed
TAIL_LINES = 15


@dataclass(frozen=True)
class ShearTest:
    """What determines one simulated test: the config, the normal stress and the seed."""

    config: Config
    normal_stress: float
    seed: int
    shared_sample: bool = True

    @property
    def label(self) -> str:
        return f"sigma={self.normal_stress:g} Pa seed={self.seed}"


@dataclass(frozen=True)
class TestRecord:
    result: dict
    run_dir: Path
    reused: bool

    @property
    def ok(self) -> bool:
        return self.result["status"] == "ok"


def sample_script(test: ShearTest) -> str:
    """Preparation does not depend on the normal stress or on cohesion (bonds come later)."""
    config = test.config.with_material(normal_cohesion=0.0, shear_cohesion=0.0)
    return render_shear_script(
        config, normal_stress=0.0, seed=test.seed, mode="prepare", sample_file=SAMPLE_FILE
    )


def test_script(test: ShearTest, sample_key: str | None) -> str:
    if sample_key is None:
        return render_shear_script(test.config, test.normal_stress, test.seed)
    return render_shear_script(
        test.config,
        test.normal_stress,
        test.seed,
        sample_file=f"../../samples/{sample_key}/{SAMPLE_FILE}",
        own_sample=False,
    )


def test_key(test: ShearTest, engine: YadeEngine) -> str:
    """The run-store key of a test, without running anything."""
    sample_key = content_key(sample_script(test), engine.version) if test.shared_sample else None
    return content_key(test_script(test, sample_key), engine.version)


def run_test(
    test: ShearTest, store: RunStore, on_start: Callable[[], None] = lambda: None
) -> TestRecord:
    """Find the test in the store or run it; `on_start` fires only when YADE really runs."""
    engine = find_engine(test.config.yade.executable)
    sample_key = None
    if test.shared_sample:
        sample_key = content_key(sample_script(test), engine.version)
    script = test_script(test, sample_key)
    key = content_key(script, engine.version)
    found = store.finished("tests", key)
    if found is not None:
        return TestRecord(found, store.directory("tests", key), reused=True)
    with store.claim("tests", key):
        found = store.finished("tests", key)
        if found is not None:
            return TestRecord(found, store.directory("tests", key), reused=True)
        on_start()
        failure = _ensure_sample(test, store, engine, sample_key) if sample_key else None
        run_dir = store.fresh_directory("tests", key)
        (run_dir / SCRIPT_FILE).write_text(script)
        if failure is None:
            outcome = run_script(
                engine, run_dir / SCRIPT_FILE, test.config.yade.threads, test.config.yade.timeout_s
            )
            result = _assess(test, run_dir, outcome.exit_code, outcome.timed_out)
            result["wall_time_s"] = outcome.wall_time_s
        else:
            result = _base_result(test) | failure | {"wall_time_s": 0.0}
        result["yade_version"] = engine.version
        result["key"] = key
        result["sample_key"] = sample_key
        write_json_atomic(run_dir / RESULT_FILE, result)
        return TestRecord(result, run_dir, reused=False)


def _ensure_sample(
    test: ShearTest, store: RunStore, engine: YadeEngine, sample_key: str
) -> dict | None:
    """Prepare the shared sample once; returns a failure record when preparation failed."""
    with store.claim("samples", sample_key):
        found = store.finished("samples", sample_key)
        if found is None:
            run_dir = store.fresh_directory("samples", sample_key)
            (run_dir / SCRIPT_FILE).write_text(sample_script(test))
            outcome = run_script(
                engine, run_dir / SCRIPT_FILE, test.config.yade.threads, test.config.yade.timeout_s
            )
            found = _classify_exit(run_dir, outcome.exit_code, outcome.timed_out) or {
                "status": "ok"
            }
            found["wall_time_s"] = outcome.wall_time_s
            write_json_atomic(run_dir / RESULT_FILE, found)
    if found["status"] == "ok":
        return None
    return {k: v for k, v in found.items() if k != "wall_time_s"} | {
        "failure_message": f"sample preparation failed: {found.get('failure_message', '')}"
    }


def _base_result(test: ShearTest) -> dict:
    config = test.config
    return {
        "normal_stress_pa": float(test.normal_stress),
        "seed": test.seed,
        "shared_sample": test.shared_sample,
        **{f"material.{k}": v for k, v in config.to_dict()["material"].items()},
        "walls.friction_deg": config.walls.friction_deg,
    }


def _tail(path: Path) -> str:
    try:
        return "\n".join(path.read_text(errors="replace").splitlines()[-TAIL_LINES:])
    except FileNotFoundError:
        return ""


def _classify_exit(run_dir: Path, exit_code: int | None, timed_out: bool) -> dict | None:
    """The failure of a YADE process, if it failed: a kind, a message and its output tail."""
    if timed_out:
        kind, message = "timeout", "YADE did not finish within yade.timeout_s"
    elif (run_dir / "failure.json").exists():
        reported = read_json(run_dir / "failure.json")
        kind, message = reported["kind"], reported["message"]
    elif exit_code != 0:
        kind, message = "script_error", f"YADE exited with status {exit_code}"
    else:
        return None
    return {
        "status": kind,
        "failure_message": message,
        "output_tail": _tail(run_dir / "stderr.txt") or _tail(run_dir / "stdout.txt"),
    }


def _assess(test: ShearTest, run_dir: Path, exit_code: int | None, timed_out: bool) -> dict:
    """Turn a finished YADE run into the test's result record, with its checks."""
    result = _base_result(test)
    failure = _classify_exit(run_dir, exit_code, timed_out)
    if failure is not None:
        return result | failure
    try:
        scene = json.loads((run_dir / "scene.json").read_text())
        log = read_force_log(run_dir / "force_log.csv")
        summary = summarize(log, test.normal_stress, test.config.shear.displacement)
    except (FileNotFoundError, json.JSONDecodeError, ForceLogError) as err:
        return result | {"status": "bad_log", "failure_message": str(err)}
    result |= summary.to_dict()
    result |= {
        "n_particles": scene["n_particles"],
        "n_escaped": scene["n_escaped"],
        "steps": scene["steps"],
        "timestep_s": scene["timestep_s"],
        "critical_timestep_s": scene["critical_timestep_s"],
        "sample_height_m": scene["sample_height_m"],
        "inertial_number": inertial_number(test.config, scene, test.normal_stress),
        "phases": scene["phases"],
        "status": "ok",
    }
    if scene["n_escaped"] > 0:
        result |= {"status": "escaped", "failure_message": f"{scene['n_escaped']} escaped"}
    elif summary.servo_max_rel_error > SERVO_TOLERANCE:
        result |= {
            "status": "servo_lost",
            "failure_message": f"normal stress off by {summary.servo_max_rel_error:.1%} "
            f"during shear (limit {SERVO_TOLERANCE:.0%})",
        }
    return result


def inertial_number(config: Config, scene: dict, normal_stress: float) -> float:
    """I = shear rate * mean diameter * sqrt(density / sigma), the rate over the sample height."""
    rate = config.shear.velocity / scene["sample_height_m"]
    return rate * scene["mean_diameter_m"] * math.sqrt(config.particles.density / normal_stress)
