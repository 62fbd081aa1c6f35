"""Failure detection for one finished YADE run: small checks, each with one job.

Each check looks at one thing (the exit, the force log, escapes, the servo) and returns a
Failure or None; the first failure decides the test's status. The retry policy says which
failures a new attempt can cure and how the attempt differs.
"""

from __future__ import annotations

import json
import signal
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import pandas as pd

from yadecal.sim.analysis import ForceLogError, NonFiniteLogError, read_force_log
from yadecal.sim.outcomes import FailureKind

SERVO_TOLERANCE = 0.10  # a test whose normal stress strays further during shear is failed
TAIL_LINES = 15


@dataclass(frozen=True)
class Failure:
    kind: FailureKind
    message: str


@dataclass
class FinishedRun:
    """What a check may look at; checks fill in `scene` and `log` as they read them."""

    run_dir: Path
    exit_code: int | None
    timed_out: bool
    launch_error: str | None = None
    scene: dict = field(default_factory=dict)
    log: pd.DataFrame | None = None

    def tail(self) -> str:
        for name in ("stderr.txt", "stdout.txt"):
            try:
                text = (self.run_dir / name).read_text(errors="replace")
            except FileNotFoundError:
                continue
            if text.strip():
                return "\n".join(text.splitlines()[-TAIL_LINES:])
        return ""


def timed_out(run: FinishedRun) -> Failure | None:
    if run.timed_out:
        return Failure(FailureKind.TIMEOUT,
                       "YADE did not finish within yade.timeout_s and was killed")
    return None


_LAUNCH_EXIT_CODES = (126, 127)  # the shell's "cannot execute" and "not found"
_IMPORT_ERRORS = ("ModuleNotFoundError", "ImportError")


def launched(run: FinishedRun) -> Failure | None:
    """The interpreter could not start, or could not import YADE: the installation, not the
    test, failed."""
    if run.launch_error is not None:
        return Failure(FailureKind.LAUNCHER_ERROR, f"YADE could not be started: {run.launch_error}")
    if run.exit_code in _LAUNCH_EXIT_CODES:
        return Failure(FailureKind.LAUNCHER_ERROR,
                       f"YADE could not be started (status {run.exit_code})")
    if run.exit_code == 1 and any(name in run.tail() for name in _IMPORT_ERRORS):
        return Failure(FailureKind.LAUNCHER_ERROR, "YADE's Python modules could not be imported")
    return None


_CRASH_SIGNALS = frozenset({signal.SIGSEGV, signal.SIGABRT, signal.SIGFPE, signal.SIGBUS})


def killed_from_outside(run: FinishedRun) -> Failure | None:
    """A signal that YADE did not raise itself (the OOM killer, an administrator's kill)."""
    code = run.exit_code
    if code is None or code >= 0 or -code in _CRASH_SIGNALS:
        return None
    name = signal.Signals(-code).name if -code in signal.valid_signals() else str(-code)
    return Failure(FailureKind.KILLED, f"YADE was killed by signal {name} from outside yadecal")


def reported_by_script(run: FinishedRun) -> Failure | None:
    """The script's own diagnosis (bad packing, not settled, exploded, escaped, ...)."""
    path = run.run_dir / "failure.json"
    if path.exists():
        reported = json.loads(path.read_text())
        try:
            return Failure(FailureKind(reported["kind"]), reported["message"])
        except ValueError:  # no FailureKind: a script this yadecal did not render
            return Failure(FailureKind.SCRIPT_ERROR, f"the script reported an unknown failure "
                           f"{reported['kind']!r}: {reported['message']}")
    return None


def exit_status(run: FinishedRun) -> Failure | None:
    code = run.exit_code
    if code is not None and code < 0:
        return Failure(FailureKind.SCRIPT_ERROR,
                       f"YADE crashed with signal {signal.Signals(-code).name}")
    if code != 0:
        return Failure(FailureKind.SCRIPT_ERROR, f"YADE exited with status {code}")
    return None


def scene_written(run: FinishedRun) -> Failure | None:
    try:
        run.scene = json.loads((run.run_dir / "scene.json").read_text())
    except (FileNotFoundError, json.JSONDecodeError) as err:
        return Failure(FailureKind.BAD_LOG, f"scene.json missing or unreadable: {err}")
    return None


def force_log_complete(run: FinishedRun) -> Failure | None:
    try:
        run.log = read_force_log(run.run_dir / "force_log.csv")
    except NonFiniteLogError as err:
        return Failure(FailureKind.EXPLODED, str(err))
    except ForceLogError as err:
        return Failure(FailureKind.BAD_LOG, str(err))
    return None


def nothing_escaped(run: FinishedRun) -> Failure | None:
    if run.scene["n_escaped"] > 0:
        return Failure(FailureKind.ESCAPED, f"{run.scene['n_escaped']} particle(s) left the box")
    return None


Check = Callable[[FinishedRun], Failure | None]
# A preparation writes no force log: its run is judged by how it ended.
PREPARATION_CHECKS: tuple[Check, ...] = (
    timed_out, launched, killed_from_outside, reported_by_script, exit_status,
)
CHECKS: tuple[Check, ...] = PREPARATION_CHECKS + (
    scene_written, force_log_complete, nothing_escaped,
)


def first_failure(run: FinishedRun, checks: tuple[Check, ...] = CHECKS) -> Failure | None:
    for check in checks:
        failure = check(run)
        if failure is not None:
            return failure
    return None


def servo_held(servo_max_rel_error: float) -> Failure | None:
    """Applied after the log is summarised: the strength of a test whose normal stress
    strayed is the strength at another normal stress."""
    if servo_max_rel_error > SERVO_TOLERANCE:
        return Failure(
            FailureKind.SERVO_LOST,
            f"normal stress off by {servo_max_rel_error:.1%} during shear "
            f"(limit {SERVO_TOLERANCE:.0%})",
        )
    return None


# Retry policy: what a new attempt changes, for the failures a new attempt can cure.
# An error in the script, an escape through the walls or a servo that lost the stress would
# only happen again; a timestep too large for the contacts shows as an explosion, a hang or
# a sample that never comes to rest; a cloud that does not fit may fit with another seed.
MAX_RETRIES = 2
TIMESTEP_FACTOR = 0.25
RESEED_OFFSET = 1000
SMALLER_TIMESTEP = frozenset({
    FailureKind.EXPLODED, FailureKind.TIMEOUT, FailureKind.NOT_SETTLED,
    FailureKind.NOT_CONSOLIDATED,
})
ANOTHER_SEED = frozenset({FailureKind.BAD_PACKING})


# Failures of the machine, not of the test: kept in result.json for the user to read, but
# never reused, so the next command runs the test again (with a longer yade.timeout_s, a
# repaired installation, memory freed).
ENVIRONMENTAL = frozenset({FailureKind.TIMEOUT, FailureKind.KILLED, FailureKind.LAUNCHER_ERROR})


# Contact overlap over radius that a normal stress forces, about 4 sigma / E for spheres of
# radius R carrying sigma (2R)^2 on a contact stiffness E R. Past a few percent the packing
# is crushed whatever the timestep: retrying with a smaller one only costs time.
OVERLAP_LIMIT = 0.05


def overloaded(normal_stress: float, young: float) -> Failure | None:
    overlap = 4.0 * normal_stress / young
    if overlap <= OVERLAP_LIMIT:
        return None
    return Failure(
        FailureKind.EXPLODED,
        f"the normal stress {normal_stress:g} Pa presses the particles about {overlap:.0%} of "
        f"their radius into each other (4 sigma / material.young, limit "
        f"{OVERLAP_LIMIT:.0%}); a smaller timestep cannot help: lower the normal stress or "
        "raise material.young",
    )


def retry_change(kind: str) -> str | None:
    if kind in SMALLER_TIMESTEP:
        return "smaller_timestep"
    if kind in ANOTHER_SEED:
        return "another_seed"
    return None
