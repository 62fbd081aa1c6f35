"""What a written config will cost, before any YADE: the steps of one test from its scene
(its seed's settling from the height its cloud falls, a consolidation's measured count of
steps, its shear's travel), the measured cost of a particle-step, and the tests a calibration
needs from a noise model of a scene of that size, by the plan's own rule
(plan.expected_tests). `calibrate --plan` then measures what this only estimates
(benchmarks/init_cost.py compares the two)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from yadecal.calibration.study.pilot import PILOT_LINES, duration, expected_tests
from yadecal.calibration.target.problem import NOISE_SIGMAS
from yadecal.config import Config
from yadecal.sim.scripts import GRAVITY, Protocol

# Measured figures, each from benchmarks/README.md and the result file named.
#
# A particle-step's cost, us, one thread, as init_cost.py measured it on one machine (an AMD
# EPYC) within one hour (results/init_cost.md and init_cost_repeat.md: a line's core-seconds
# per test, less its start-ups, over its weighted steps below; no bonds): 0.61 us at 1,853
# spheres (0.615 and 0.604 in two runs) and 1.36 at 3,700, linear in log(count) between them
# and held below; beyond 3,700, not measured there, grown as step_cost.py's 0.82 / 1.23 / 1.74
# us at 1,500 / 5,000 / 10,000 spheres (results/step_cost.md: the ASTM scene's bonded shear,
# an Intel Xeon). The same machine ran the 1,853-sphere line at 0.41 us five hours before
# (benchmarks/README.md): its speed varies by that much, and `calibrate --plan` measures it.
# Not a bonded and an unbonded figure: in one run (results/scaling_astm.md) the consolidation,
# before any bond forms, cost 0.76-1.01 of the bonded shear per particle-step.
MEASURED_COUNTS, MEASURED_US = (1_853, 3_700), (0.61, 1.36)
STEP_COST_US = (0.82, 1.23, 1.74)
_SIZES = (1_500, 5_000, 10_000)
# Settling spheres touch fewer others: settling cost 0.45 / 0.45 / 0.48 of the consolidation
# per particle-step at 1,500 / 5,000 / 10,000 spheres (results/scaling_astm.md).
SETTLE_COST_SHARE = 0.45
# Settling: the cloud falls from its top (its solid volume at the pour's packing over the
# area), damped as the script's fall_time, then calms. The calm took 0.0137-0.0177 s in each
# scene measured: scaling_astm's (38,200 / 44,000 / 49,000 steps at 2.9e-6 s,
# results/scaling_astm.md) and init_cost's (72,800 at 9.0e-7 s, the README).
CALM_S = 0.014
# Consolidation: a count of steps, not a time: 12,400 / 13,800 / 15,600 at 1,500 / 5,000 /
# 10,000 spheres (results/scaling_astm.md, at 2.9e-6 s) and 14,000 at 1,853 (init_cost, at
# 9.0e-7 s, a timestep 3.2 times shorter). A Jenike test's unload to its normal stress is
# taken as one more (not measured).
CONSOLIDATE_STEPS = (12_400, 13_800, 15_600)
STARTUP_S = 1.26  # s: starting YADE's interpreter, per process (results/scaling_astm.md)
NOISE_AT_600 = 0.117  # sd of one test's peak over its mean at 600 spheres (peak_estimators)
FIGURES = ("benchmarks/README.md: init_cost.py (0.61 / 1.36 us per particle-step at 1,853 / "
           "3,700 spheres; 72,800 settling and 14,000 consolidating steps), step_cost.py (the "
           "growth beyond: 1.23 / 1.74 us at 5,000 / 10,000 spheres), scaling_astm "
           "(settling's calm and cost share, 12,400-15,600 consolidating steps), "
           "peak_estimators.py (one test's peak varies by 0.117 of itself at 600 spheres; "
           "taken as 1/sqrt(count))")


def _at(count: int, values: tuple[float, ...]) -> float:
    """A measured figure at `count` spheres: linear in log(count), held beyond the ends."""
    return float(np.interp(math.log(count), np.log(_SIZES), values))


def us_per_step(count: int) -> float:
    """The cost of a particle-step at `count` spheres: init_cost's, linear in log(count)
    between its sizes and held below them; beyond them grown as step_cost's."""
    largest = MEASURED_COUNTS[-1]
    if count <= largest:
        return float(np.interp(math.log(count), np.log(MEASURED_COUNTS), MEASURED_US))
    return MEASURED_US[-1] * _at(count, STEP_COST_US) / _at(largest, STEP_COST_US)


@dataclass(frozen=True)
class Steps:
    """One test's steps by phase, with its share of what the tests of its seed share: the
    settled sample (and in the Jenike procedure the consolidation and the pre-shear)."""

    settle: float
    consolidate: float
    shear: float  # its shear, and its share of a Jenike pre-shear
    processes: float  # YADE processes, its share of the shared ones

    @property
    def total(self) -> int:
        return math.ceil(self.settle + self.consolidate + self.shear)

    def weighted(self) -> float:
        """The steps at a consolidation's or shear's cost per particle-step."""
        return SETTLE_COST_SHARE * self.settle + self.consolidate + self.shear


@dataclass(frozen=True)
class Cost:
    count: int
    steps: Steps
    us_per_step: float
    seconds_per_test: float
    noise: float  # sd of one test's strength over its mean
    per_line: int
    for_tolerance: int  # tests near the final point, for the target's precision
    expected: int  # tests of the calibration, the plan's rule
    plan_tests: int  # of `calibrate --plan`: its pilot and bound lines (reused after)
    cores: int

    @property
    def hours(self) -> float:
        return self.expected * self.seconds_per_test / self.cores / 3600.0

    @property
    def getting_there(self) -> int:
        return self.expected - max(self.for_tolerance, self.per_line)

    def describe(self) -> list[str]:
        plan_s = self.plan_tests * self.seconds_per_test / self.cores
        steps = self.steps
        return [
            f"one test: {self.count} spheres x {steps.total} steps ({steps.settle:.0f} its "
            f"share of settling, at {SETTLE_COST_SHARE:g} of the cost; {steps.consolidate:.0f} "
            f"consolidating; {steps.shear:.0f} shearing) x {self.us_per_step:.2f} us per "
            f"particle-step + {steps.processes:.2f} x {STARTUP_S:g} s start-up = "
            f"{self.seconds_per_test:.0f} s",
            f"noise of one test: {self.noise:.3f} of its strength; for the tolerances, about "
            f"{self.for_tolerance} tests near the final point; expected {self.expected} shear "
            f"tests in all (plan.expected_tests)",
            f"calibrate --plan: {self.plan_tests} tests, {duration(plan_s)} on {self.cores} "
            f"cores; the calibration: about {duration(self.hours * 3600.0)} on {self.cores} "
            "cores",
        ]


def timestep(config: Config) -> float:
    """YADE's PWaveTimeStep for spheres, times the config's safety, s."""
    particles = config.particles
    return config.shear.timestep_safety * particles.smallest_radius() * math.sqrt(
        particles.density / config.material.young)


def settle_steps(config: Config) -> float:
    """A seed's settling: its cloud's fall from its top, damped (the script's fall_time),
    then CALM_S of calming, at the timestep."""
    top = config.particles.solid_volume() / (Protocol.cloud_packing * config.box.area())
    fall = math.sqrt(2.0 * top / (GRAVITY * (1.0 - config.shear.damping)))
    return (fall + CALM_S) / timestep(config)


def one_test_steps(config: Config) -> Steps:
    """Steps of one test of a line: its share of its seed's settled sample (shared by the
    line's normal stresses, sim/runner), its consolidation, its shear, and in the Jenike
    procedure its share of its seed's consolidation and pre-shear (at its longest) and its
    unload. Shared stages the calibration's later points reuse are not subtracted."""
    shear = config.shear
    count, stresses = config.particles.count, len(shear.normal_stresses)
    dt = timestep(config)
    consolidate = _at(count, CONSOLIDATE_STEPS)
    travel = shear.displacement
    if shear.procedure == "jenike":  # the seed's consolidation and pre-shear, then unloads
        travel += shear.preshear_travel() / stresses
        return Steps(settle_steps(config) / stresses, consolidate * (1.0 + 1.0 / stresses),
                     travel / (shear.velocity * dt), 1.0 + 3.0 / stresses)
    own = shear.reuse_consolidation  # a consolidation of its own, saved by its own process
    return Steps(settle_steps(config) / stresses, consolidate, travel / (shear.velocity * dt),
                 1.0 + float(own) + 1.0 / stresses)


def estimate(config: Config, cores: int) -> Cost:
    """The cost of calibrating `config` (its target resolved) on `cores` local processes."""
    count = config.particles.count
    steps = one_test_steps(config)
    us = us_per_step(count)
    seconds = count * steps.weighted() * us * 1e-6 + steps.processes * STARTUP_S
    noise = NOISE_AT_600 * math.sqrt(600 / count)
    shear, target = config.shear, config.target
    per_line = len(shear.normal_stresses) * shear.repeats
    se = line_se(shear.normal_stresses, shear.repeats, target.estimate.phi_deg,
                 target.estimate.c_pa, noise)
    precision = np.maximum([target.phi_tol_deg, target.c_tol_pa],
                           [target.estimate.phi_se_deg, target.estimate.c_se_pa]) / NOISE_SIGMAS
    for_tolerance = math.ceil(per_line * float(np.max((se / precision) ** 2)))
    parameters = config.calibration.parameters
    bounds = sum((p.min != p.start) + (p.max != p.start) for p in parameters)
    return Cost(count, steps, us, seconds, noise, per_line, for_tolerance,
                expected_tests(for_tolerance, per_line, len(parameters)),
                (PILOT_LINES + bounds) * per_line, cores)


def line_se(stresses, repeats: int, phi_deg: float, c_pa: float, noise: float) -> np.ndarray:
    """Standard errors of phi (deg) and c (Pa) of one line of `repeats` tests at each stress,
    each test's strength varying by `noise` of itself (weighted least squares)."""
    sigma = np.repeat(np.asarray(stresses, dtype=float), repeats)
    slope = math.tan(math.radians(phi_deg))
    sd = noise * (slope * sigma + c_pa)
    design = np.column_stack([sigma, np.ones_like(sigma)]) / sd[:, None]
    covariance = np.linalg.inv(design.T @ design)
    slope_se, c_se = np.sqrt(np.diag(covariance))
    return np.array([math.degrees(slope_se / (1.0 + slope**2)), c_se])


def trades(cost: Cost, hours: float, config: Config, fewer) -> list[str]:
    """What to give up, and how much, to bring the calibration within `hours`: fewer
    particles (`fewer(count)` is the cost at that budget, or None below the proportions'
    least), wider tolerances, or more cores."""
    target = config.target
    lines = [f"over --hours {hours:g}: the calibration is expected to take "
             f"{cost.hours:.1f} h on {cost.cores} cores; to fit it:"]
    cores = math.ceil(cost.expected * cost.seconds_per_test / 3600.0 / hours)
    lines.append(f"  a cluster: {cores} cores (executor.jobs, or [executor.jobqueue]; "
                 "docs/cluster.md)")
    affordable = hours * 3600.0 * cost.cores / cost.seconds_per_test - cost.getting_there
    if affordable >= cost.per_line and cost.for_tolerance > affordable:
        wider = math.sqrt(cost.for_tolerance / affordable)
        lines.append(f"  wider tolerances: x {wider:.2g}, target.phi_tol_deg = "
                     f"{target.phi_tol_deg * wider:.3g} and target.c_tol_pa = "
                     f"{target.c_tol_pa * wider:.3g}")
    else:
        lines.append("  wider tolerances alone cannot: the lines getting to the target take "
                     f"{cost.getting_there * cost.seconds_per_test / cost.cores / 3600:.1f} h")
    count = cost.count
    while (count := math.floor(count * 0.8)) > 0 and (smaller := fewer(count)) is not None:
        if smaller.hours <= hours:
            lines.append(f"  fewer particles (a coarser scale): --particles {smaller.count}, "
                         f"about {smaller.hours:.1f} h")
            break
    else:
        lines.append("  fewer particles cannot: no count that keeps ASTM D3080's proportions "
                     f"in this cell fits {hours:g} h")
    return lines
