"""Calibrate DEM micro-parameters so the simulated failure line matches the measured one.

A failure-line evaluation costs minutes of YADE, so this is a trust-region Gauss-Newton method on a
finite-difference Jacobian that is kept up to date with Broyden updates and re-measured only when a
step fails.  It works in scaled parameters u = (p - min) / (max - min) and in tolerance-scaled
residuals, and it stops with an explicit reason: converged, noise floor, budget or a blocking bound.
"""

from __future__ import annotations

import enum
import math
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np
from scipy.optimize import lsq_linear

from yadecal.journal import Journal

COHESION_PARAMETERS = frozenset({"normal_cohesion", "shear_cohesion", "cohesion"})
METHODS = ("staged", "joint")

PERTURBATION = 0.15  # sensitivity step in u: large against the noise of a fitted failure line
TRUST_RADIUS = 0.5  # largest step of any scaled parameter
MIN_TRUST_RADIUS = TRUST_RADIUS / 32  # steps below ~1.5 % of a range drown in the noise
NOISE_SIGMAS = 2.0  # differences within this many standard errors are noise
NEGLIGIBLE = 1e-3  # a step predicted to reduce the error by less than this fraction is useless
AT_BOUND = 1e-9  # scaled distance that counts as sitting on a bound

MACROS = ("phi", "c")
PHI, C = 0, 1

Evaluate = Callable[[list[dict[str, float]]], Sequence[Any]]


def _quiet(_message: str) -> None:
    """Default log: discard."""


@dataclass(frozen=True)
class Parameter:
    name: str
    start: float
    min: float
    max: float

    def __post_init__(self):
        if not self.min < self.max:
            raise ValueError(f"{self.name}: min {self.min} must be below max {self.max}")
        if not self.min <= self.start <= self.max:
            raise ValueError(f"{self.name}: start {self.start} is outside [{self.min}, {self.max}]")


@dataclass(frozen=True)
class Target:
    phi_deg: float
    c_pa: float
    phi_tol_deg: float
    c_tol_pa: float

    def __post_init__(self):
        if not (self.phi_tol_deg > 0 and self.c_tol_pa > 0):
            raise ValueError("tolerances must be positive")


@dataclass(frozen=True)
class Problem:
    parameters: tuple[Parameter, ...]
    target: Target
    method: str = "staged"
    max_simulations: int = 300
    tests_per_line: int = 16

    def __post_init__(self):
        names = [p.name for p in self.parameters]
        if not names or len(set(names)) != len(names):
            raise ValueError(f"parameter names must be present and unique: {names}")
        if self.method not in METHODS:
            raise ValueError(f"method must be one of {METHODS}, not {self.method!r}")
        if self.tests_per_line < 1:
            raise ValueError("tests_per_line must be at least 1")


class Status(enum.Enum):
    """Why a calibration stopped; exit_code is what the CLI returns."""

    CONVERGED = (
        0,
        "converged: phi = {phi:.3g} deg and c = {c:.4g} Pa are within tolerance of the target "
        "after {evaluations} evaluations ({simulations} shear tests)",
    )
    NOISE_FLOOR = (
        3,
        "stopped at the noise floor: {detail}; the tolerance is tighter than the noise of the "
        "fitted failure line, so add repeats per normal stress or widen the tolerance",
    )
    BUDGET = (
        4,
        "budget exhausted: {spent} of max_simulations={limit} shear tests are spent and the next "
        "{kind} batch needs {need} more",
    )
    BLOCKED = (5, "blocked: {detail}")

    def __init__(self, exit_code: int, template: str):
        self.exit_code = exit_code
        self.template = template

    def format_message(self, **fields) -> str:
        return self.template.format(**fields)


@dataclass(frozen=True)
class Measurement:
    """What the calibrator uses of a failure-line evaluation, and what the journal replays."""

    phi_deg: float
    c_pa: float
    phi_se_deg: float
    c_se_pa: float
    n_tests: int

    @classmethod
    def of(cls, result) -> Measurement:
        return cls(
            float(result.phi_deg),
            float(result.c_pa),
            float(result.phi_se_deg),
            float(result.c_se_pa),
            int(result.n_tests),
        )

    @property
    def values(self) -> np.ndarray:
        return np.array([self.phi_deg, self.c_pa])

    @property
    def errors(self) -> np.ndarray:
        return np.array([self.phi_se_deg, self.c_se_pa])


class CalibrationError(RuntimeError):
    """The start or a sensitivity point gave no failure line: nothing to calibrate on."""


@dataclass
class Outcome:
    status: Status
    message: str
    parameters: dict[str, float]
    parameter_se: dict[str, float]
    phi_deg: float
    c_pa: float
    phi_se_deg: float
    c_se_pa: float
    n_simulations: int
    jacobian: list[list[float]]  # d(phi_deg, c_pa) / d(parameter), physical units
    jacobian_rows: list[str]
    jacobian_columns: list[str]
    no_effect: list[str]
    iterations: list[dict]  # one per evaluation, in order

    @property
    def exit_code(self) -> int:
        return self.status.exit_code

    def to_dict(self) -> dict:
        """JSON-ready form for reports (NaN stays NaN)."""
        return {**asdict(self), "status": self.status.name, "exit_code": self.exit_code}


@dataclass(frozen=True, eq=False)
class Sensitivity:
    """One-at-a-time finite differences of (phi, c) around a base point."""

    base: dict[str, float]
    base_measurement: Measurement
    names: tuple[str, ...]
    points: tuple[dict[str, float], ...]
    measurements: tuple[Measurement, ...]
    jacobian: np.ndarray  # rows (phi_deg, c_pa), columns names, per unit of each parameter
    jacobian_scaled: np.ndarray  # the same per unit of u
    measurable: tuple[bool, ...]


def _effective_method(problem: Problem) -> str:
    """Staged needs parameters in both groups; with one group empty only joint makes sense."""
    cohesive = [p.name in COHESION_PARAMETERS for p in problem.parameters]
    if problem.method == "staged" and any(cohesive) and not all(cohesive):
        return "staged"
    return "joint"


def _macros_moved_by(problem: Problem) -> dict[str, tuple[int, ...]]:
    """The macro values each parameter is expected to move, which its effect is judged on."""
    if _effective_method(problem) == "joint":
        return {p.name: (PHI, C) for p in problem.parameters}
    return {p.name: (C,) if p.name in COHESION_PARAMETERS else (PHI,) for p in problem.parameters}


def _clip(value: float, parameter: Parameter) -> float:
    return float(min(max(value, parameter.min), parameter.max))


def sensitivity(
    problem: Problem,
    evaluate: Evaluate,
    base: dict[str, float],
    base_measurement: Measurement,
    names: Sequence[str] | None = None,
    log: Callable[[str], None] = _quiet,
    directions: dict[str, int] | None = None,
) -> Sensitivity:
    """Perturb each named parameter by PERTURBATION of its range, all points in one parallel batch.

    A step goes up, or the way `directions` gives (+1 or -1), and into the interior when that
    would leave the range; `base_measurement` is the base point's line.  A parameter whose
    effect on every macro value it should move
    stays within NOISE_SIGMAS combined standard errors is logged and marked not measurable.
    """
    by_name = {p.name: p for p in problem.parameters}
    names = tuple(by_name) if names is None else tuple(names)
    points = []
    for name in names:
        parameter = by_name[name]
        span = parameter.max - parameter.min
        sign = (directions or {}).get(name, 1)
        if not parameter.min <= base[name] + sign * PERTURBATION * span <= parameter.max:
            sign = -sign
        step = sign * PERTURBATION * span
        points.append({**base, name: _clip(base[name] + step, parameter)})
    measured = [Measurement.of(result) for result in evaluate(points)]
    if len(measured) != len(points):
        raise ValueError(f"evaluate returned {len(measured)} results for {len(points)} points")
    for point, m in zip([base, *points], [base_measurement, *measured], strict=True):
        if not np.all(np.isfinite(m.values)):
            raise CalibrationError(f"no failure line could be fitted at {point}")

    delta = np.array([point[name] - base[name] for point, name in zip(points, names, strict=True)])
    span = np.array([by_name[name].max - by_name[name].min for name in names])
    difference = np.column_stack([m.values - base_measurement.values for m in measured])
    noise = NOISE_SIGMAS * np.sqrt(
        base_measurement.errors[:, None] ** 2 + np.column_stack([m.errors for m in measured]) ** 2
    )
    moved = _macros_moved_by(problem)
    measurable = []
    for j, name in enumerate(names):
        rows = list(moved[name])
        quiet = bool(np.all(np.abs(difference[rows, j]) <= noise[rows, j]))
        if quiet:
            effects = ", ".join(
                f"|d{MACROS[k]}| = {abs(difference[k, j]):.3g} <= {noise[k, j]:.3g}" for k in rows
            )
            log(
                f"{name} has no measurable effect ({effects} = {NOISE_SIGMAS:g} combined standard "
                f"errors, for a change of {delta[j]:+.4g}); it is excluded from the steps"
            )
        measurable.append(not quiet)
    jacobian = difference / delta
    return Sensitivity(
        base=dict(base),
        base_measurement=base_measurement,
        names=names,
        points=tuple(points),
        measurements=tuple(measured),
        jacobian=jacobian,
        jacobian_scaled=jacobian * span,
        measurable=tuple(measurable),
    )


def _result_record(result) -> dict:
    """Journal form of a result: its own to_dict() extras plus the fields the calibrator replays."""
    record = dict(result.to_dict()) if hasattr(result, "to_dict") else {}
    record.update(asdict(Measurement.of(result)))
    return record


def _trust_step(jacobian: np.ndarray, residual: np.ndarray, u: np.ndarray, radius: float):
    """Gauss-Newton step bounded by the trust box and by the bounds [0, 1] of u.

    Bounded least squares instead of a projected step: a parameter held at its bound is
    compensated by the free ones, and when nothing helps the step is zero, which is the BLOCKED
    test.  BVLS solves the free variables with lstsq, so an underdetermined stage (two friction
    parameters for phi) takes the smallest change in u.
    """
    bounds = (np.maximum(-radius, -u), np.minimum(radius, 1.0 - u))
    return lsq_linear(jacobian, -residual, bounds=bounds, method="bvls").x


@dataclass(frozen=True)
class _Stage:
    name: str  # "phi", "c" or "joint"
    rows: tuple[int, ...]  # macro values matched
    columns: tuple[int, ...]  # parameters moved


class _Run:
    """State of one calibration: best point, Jacobian estimate in u, spent budget, history."""

    def __init__(self, problem: Problem, evaluate: Evaluate, journal: Journal | None, log):
        self.problem, self.evaluate, self.journal, self.log = problem, evaluate, journal, log
        self.target = problem.target
        self.names = tuple(p.name for p in problem.parameters)
        self.lower = np.array([p.min for p in problem.parameters])
        self.span = np.array([p.max - p.min for p in problem.parameters])
        everything = tuple(range(len(self.names)))
        if _effective_method(problem) == "staged":
            cohesive = tuple(i for i in everything if self.names[i] in COHESION_PARAMETERS)
            friction = tuple(i for i in everything if i not in cohesive)
            self.stages = (_Stage("phi", (PHI,), friction), _Stage("c", (C,), cohesive))
        else:
            self.stages = (_Stage("joint", (PHI, C), everything),)
        self.best_point = {p.name: float(p.start) for p in problem.parameters}
        self.best: Measurement | None = None
        self.jacobian = np.full((2, len(self.names)), np.nan)
        self.fresh: set[int] = set()  # columns measured at the current best point
        self.excluded: set[int] = set()  # columns without measurable effect
        self.spent = 0
        self.iterations: list[dict] = []
        self.stage = self.stages[0]
        self.radius = TRUST_RADIUS
        self.failed = False  # a step of the current stage did not reduce the error
        self.remeasure = False  # the Jacobian at the best point is needed before the next step

    # -- evaluations -------------------------------------------------------------------------

    def _measure(self, points: list[dict[str, float]]) -> list[Measurement]:
        """Evaluate a batch, replaying journaled points and journaling new ones one by one."""
        journal = self.journal
        results = [journal.lookup(point) if journal else None for point in points]
        results = [record and record["result"] for record in results]
        missing = [i for i, result in enumerate(results) if result is None]
        if len(missing) < len(points):
            replayed = len(points) - len(missing)
            self.log(f"replaying {replayed} of {len(points)} evaluations from the journal")
        if missing:
            new = list(self.evaluate([points[i] for i in missing]))
            if len(new) != len(missing):
                raise ValueError(f"evaluate returned {len(new)} results for {len(missing)} points")
            for i, result in zip(missing, new, strict=True):
                results[i] = _result_record(result)
                if journal and results[i].get("replayable", True):
                    journal.append(points[i], results[i])
        fields = Measurement.__dataclass_fields__
        return [Measurement(**{key: result[key] for key in fields}) for result in results]

    def _affordable(self, n_points: int) -> bool:
        need = n_points * self.problem.tests_per_line
        return self.spent + need <= self.problem.max_simulations

    def _record(self, kind: str, stage: _Stage, point: dict, m: Measurement, accepted=None):
        self.spent += m.n_tests
        u = self._scaled(point)
        self.iterations.append(
            {
                "index": len(self.iterations),
                "kind": kind,
                "stage": stage.name,
                "parameters": dict(point),
                "scaled": dict(zip(self.names, u.tolist(), strict=True)),
                "phi_deg": m.phi_deg,
                "c_pa": m.c_pa,
                "phi_se_deg": m.phi_se_deg,
                "c_se_pa": m.c_se_pa,
                "error": self._error(stage, m),
                "accepted": accepted,
                "n_simulations": self.spent,
            }
        )

    def _adopt(self, study: Sensitivity, kind: str, stage: _Stage) -> None:
        """Record a sensitivity study and take over its Jacobian columns and exclusions."""
        for point, m in zip(study.points, study.measurements, strict=True):
            self._record(kind, stage, point, m)
        for j, name in enumerate(study.names):
            i = self.names.index(name)
            self.jacobian[:, i] = study.jacobian_scaled[:, j]
            self.fresh.add(i)
            if not study.measurable[j]:
                self.excluded.add(i)

    def _toward_target(self, m: Measurement) -> dict[str, int]:
        """Perturb each parameter the way that should close its own macro's gap (cohesion
        raises c, the other parameters are taken to raise phi), so a perturbed point
        is also a trial move and may already land within tolerance."""
        residual = self._residual(m)
        return {
            name: -1 if residual[C if name in COHESION_PARAMETERS else PHI] > 0 else 1
            for name in self.names
        }

    def _take_best_of(self, study: Sensitivity) -> None:
        """Continue from a perturbed point that beats the base: in tolerance first, then by
        error.  The Jacobian is a difference between the two points, valid at either."""
        def rank(m: Measurement) -> tuple[int, float]:
            return len(self._off_target(m)), self._error(self.stage, m)

        best = min(range(len(study.points)), key=lambda j: rank(study.measurements[j]))
        if rank(study.measurements[best]) < rank(self.best):
            self.best_point, self.best = dict(study.points[best]), study.measurements[best]
            self.iterations[len(self.iterations) - len(study.points) + best]["accepted"] = True
            self.fresh.clear()  # measured from a neighbour: re-measure rather than stop on it
            self.log(f"continuing from the perturbed point {self._show(self.best_point)}")

    # -- geometry ----------------------------------------------------------------------------

    def _scaled(self, point: dict[str, float]) -> np.ndarray:
        return (np.array([point[name] for name in self.names]) - self.lower) / self.span

    def _residual(self, m: Measurement) -> np.ndarray:
        t = self.target
        return np.array([(m.phi_deg - t.phi_deg) / t.phi_tol_deg, (m.c_pa - t.c_pa) / t.c_tol_pa])

    def _error(self, stage: _Stage, m: Measurement) -> float:
        return float(np.linalg.norm(self._residual(m)[list(stage.rows)]))

    def _off_target(self, m: Measurement) -> list[int]:
        t = self.target
        off = [abs(m.phi_deg - t.phi_deg) > t.phi_tol_deg, abs(m.c_pa - t.c_pa) > t.c_tol_pa]
        return [k for k in (PHI, C) if off[k]]

    def _stage(self) -> _Stage:
        """Staged: match phi with the friction group until it is in tolerance, then c."""
        if len(self.stages) == 1:
            return self.stages[0]
        return self.stages[0] if PHI in self._off_target(self.best) else self.stages[1]

    # -- the iteration -----------------------------------------------------------------------

    def run(self) -> Outcome:
        n = len(self.names)
        if not self._affordable(1 + n):
            return self._budget("start", 1 + n)
        (self.best,) = self._measure([self.best_point])
        if not np.all(np.isfinite(self.best.values)):
            raise CalibrationError(f"no failure line could be fitted at {self.best_point}")
        self.stage = self._stage()
        self._record("start", self.stage, self.best_point, self.best)
        if self._off_target(self.best):
            self.log(f"sensitivity study at the start point: {n} evaluations in one batch")
            study = sensitivity(
                self.problem, self._measure, self.best_point, self.best,
                log=self.log, directions=self._toward_target(self.best),
            )
            self._adopt(study, "sensitivity", self.stage)
            self._take_best_of(study)
        outcome = None
        while outcome is None:
            outcome = self._iterate()
        return outcome

    def _iterate(self) -> Outcome | None:
        """One decision: stop, re-measure the Jacobian at the best point, or try a step."""
        off = self._off_target(self.best)
        if not off:
            return self._finish(
                Status.CONVERGED,
                phi=self.best.phi_deg,
                c=self.best.c_pa,
                evaluations=len(self.iterations),
                simulations=self.spent,
            )
        if self._stage() is not self.stage:
            self.stage, self.radius, self.failed = self._stage(), TRUST_RADIUS, False
            self.log(f"stage {self.stage.name}: moving {self._list(self.stage.columns)}")
        stage = self.stage
        active = [i for i in stage.columns if i not in self.excluded]
        if not active:
            return self._finish(
                Status.BLOCKED,
                detail=f"none of {self._list(stage.columns)} has a measurable effect on "
                f"{' and '.join(MACROS[k] for k in stage.rows)}",
            )
        noisy = self._within_noise(stage, off)
        if self.failed and noisy:
            return self._finish(Status.NOISE_FLOOR, detail=noisy)
        if self.remeasure:
            return self._remeasure(active)
        if self.radius < MIN_TRUST_RADIUS:
            return self._finish(
                Status.NOISE_FLOOR,
                detail=f"steps of {self.radius:.2%} of the parameter ranges no longer reduce the "
                "error although the measured Jacobian predicts they should",
            )
        return self._step(active)

    def _remeasure(self, active: list[int]) -> Outcome | None:
        if not self._affordable(len(active)):
            return self._budget("remeasure", len(active))
        self.log(f"re-measuring the Jacobian of {self._list(active)} at the best point")
        names = [self.names[i] for i in active]
        study = sensitivity(
            self.problem, self._measure, self.best_point, self.best, names, log=self.log,
            directions=self._toward_target(self.best),
        )
        self._adopt(study, "remeasure", self.stage)
        self.remeasure = False
        return None

    def _step(self, active: list[int]) -> Outcome | None:
        """Trust-region step; accept it with a Broyden update or shrink the region."""
        stage, rows = self.stage, list(self.stage.rows)
        jacobian = self.jacobian[np.ix_(rows, active)] / self._tolerances()[rows, None]
        residual = self._residual(self.best)[rows]
        u = self._scaled(self.best_point)
        step = _trust_step(jacobian, residual, u[active], self.radius)
        measured_here = set(active) <= self.fresh
        if np.linalg.norm(residual + jacobian @ step) > (1 - NEGLIGIBLE) * np.linalg.norm(residual):
            if measured_here:
                detail = self._blocked(stage, active, jacobian, residual, u)
                return self._finish(Status.BLOCKED, detail=detail)
            self.remeasure = True  # never stop on a Broyden estimate
            return None
        if not self._affordable(1):
            return self._budget("step", 1)
        point = self._moved(active, step)
        (m,) = self._measure([point])
        before, after = self._error(stage, self.best), self._error(stage, m)
        accepted = after < before
        self._record("step", stage, point, m, accepted)
        self.log(
            f"step ({stage.name}) to {self._show(point)}: phi {m.phi_deg:.4g} deg, "
            f"c {m.c_pa:.4g} Pa, error {before:.3g} -> {after:.3g} "
            f"({'accepted' if accepted else 'rejected'})"
        )
        if accepted:
            self._broyden(self._scaled(point) - u, m.values - self.best.values)
            self.best_point, self.best = point, m
            self.fresh.clear()
            self.radius = min(2 * self.radius, TRUST_RADIUS)
        else:
            self.failed = True
            self.radius = min(self.radius, float(np.max(np.abs(step)))) / 2
            self.remeasure = not measured_here
        return None

    def _tolerances(self) -> np.ndarray:
        return np.array([self.target.phi_tol_deg, self.target.c_tol_pa])

    def _moved(self, active: list[int], step: np.ndarray) -> dict[str, float]:
        """The best point moved by a step in u; untouched parameters keep their exact floats."""
        point = dict(self.best_point)
        for j, i in enumerate(active):
            parameter = self.problem.parameters[i]
            moved = point[parameter.name] + float(step[j] * self.span[i])
            point[parameter.name] = _clip(moved, parameter)
        return point

    def _broyden(self, step: np.ndarray, change: np.ndarray) -> None:
        """Rank-one secant update: the Jacobian reproduces the change observed along the step."""
        self.jacobian += np.outer(change - self.jacobian @ step, step) / (step @ step)

    def _within_noise(self, stage: _Stage, off: list[int]) -> str:
        """Describe the remaining error if it is within NOISE_SIGMAS standard errors, else ''."""
        errors = self.best.values - np.array([self.target.phi_deg, self.target.c_pa])
        units = ("deg", "Pa")
        parts = []
        for k in (k for k in stage.rows if k in off):
            limit = NOISE_SIGMAS * self.best.errors[k]
            if not abs(errors[k]) <= limit:
                return ""
            parts.append(
                f"|{MACROS[k]} - target| = {abs(errors[k]):.3g} {units[k]} is within "
                f"{NOISE_SIGMAS:g} standard errors ({limit:.3g} {units[k]})"
            )
        return " and ".join(parts)

    def _blocked(self, stage, active, jacobian, residual, u) -> str:
        """Name the bounds that hold the error up (KKT sign test), or say that none does."""
        gradient = jacobian.T @ residual
        groups: dict[tuple[str, str], list[str]] = {}
        for j, i in enumerate(active):
            parameter = self.problem.parameters[i]
            if u[i] >= 1 - AT_BOUND:
                side, outward, value = "max", 1.0, parameter.max
            elif u[i] <= AT_BOUND:
                side, outward, value = "min", -1.0, parameter.min
            else:
                continue
            if outward * gradient[j] < 0:
                k = stage.rows[int(np.argmin(outward * jacobian[:, j] * residual))]
                word = "more" if side == "max" else "less"
                groups.setdefault((MACROS[k], word), []).append(
                    f"{parameter.name} is at its {side} {float(value)}"
                )
        if groups:
            return "; ".join(
                f"{' and '.join(items)}; the target {macro} needs {word}"
                for (macro, word), items in groups.items()
            )
        return (
            f"no change of {self._list(active)} reduces the "
            f"{' and '.join(MACROS[k] for k in stage.rows)} error any further; the target is not "
            "reachable with these parameters"
        )

    def _budget(self, kind: str, n_points: int) -> Outcome:
        return self._finish(
            Status.BUDGET,
            spent=self.spent,
            limit=self.problem.max_simulations,
            kind=kind,
            need=n_points * self.problem.tests_per_line,
        )

    def _parameter_se(self) -> dict[str, float]:
        """cov = pinv(J) diag(se^2) pinv(J)^T over the measurable parameters and (phi, c).

        Taken in u, then scaled to units: with more parameters than matched values the
        unidentifiable direction is split like the steps are (smallest change in u), not by
        whichever parameter has the largest number in its units.
        """
        se = dict.fromkeys(self.names, math.nan)
        active = [
            i for i in range(len(self.names))
            if i not in self.excluded and np.all(np.isfinite(self.jacobian[:, i]))
        ]
        if self.best is None or not active:
            return se
        inverse = np.linalg.pinv(self.jacobian[:, active])
        covariance = inverse @ np.diag(self.best.errors**2) @ inverse.T
        scaled = np.sqrt(np.clip(np.diag(covariance), 0, None))
        for i, value in zip(active, scaled * self.span[active], strict=True):
            se[self.names[i]] = float(value)
        return se

    def _finish(self, status: Status, **fields) -> Outcome:
        message = status.format_message(**fields)
        self.log(message)
        m = self.best or Measurement(math.nan, math.nan, math.nan, math.nan, 0)
        return Outcome(
            status=status,
            message=message,
            parameters=dict(self.best_point),
            parameter_se=self._parameter_se(),
            phi_deg=m.phi_deg,
            c_pa=m.c_pa,
            phi_se_deg=m.phi_se_deg,
            c_se_pa=m.c_se_pa,
            n_simulations=self.spent,
            jacobian=(self.jacobian / self.span).tolist(),
            jacobian_rows=["phi_deg", "c_pa"],
            jacobian_columns=list(self.names),
            no_effect=[name for i, name in enumerate(self.names) if i in self.excluded],
            iterations=self.iterations,
        )

    def _list(self, columns) -> str:
        return ", ".join(self.names[i] for i in columns)

    def _show(self, point: dict[str, float]) -> str:
        return ", ".join(f"{name}={point[name]:.5g}" for name in self.names)


def calibrate(
    problem: Problem,
    evaluate: Evaluate,
    journal: Journal | None = None,
    log: Callable[[str], None] = _quiet,
) -> Outcome:
    """Find micro-parameters whose failure line matches problem.target.

    evaluate(points) evaluates a batch of points in parallel and returns LineResult-like objects.
    With a journal, journaled points are replayed instead of evaluated and new ones are journaled at
    once; the method is deterministic, so a restarted run follows the same path.
    """
    return _Run(problem, evaluate, journal, log).run()
