"""TEST DOUBLE of YADE's failure-line evaluation in closed form, for unit tests of the
calibrator's logic and failure handling (never a shear test): phi and c are simple functions
of the micro-parameters, so a test knows the point the calibrator must find.
"""

from __future__ import annotations

import math
from collections import Counter
from dataclasses import dataclass

import numpy as np

from yadecal.sim.outcomes import TestStatus
from yadecal.testing.common import Line, noise_rng

STRESSES = (1e3, 2e3, 3e3, 4e3)


@dataclass
class LineDouble(Line):
    """The double's line with numpy extras in its record, which the journal must store."""

    def to_dict(self):
        return {
            "normal_stresses_pa": np.array(STRESSES), "phi_deg": np.float64(-1.0),
            "tests": self.tests,
        }


class AnalyticShearDouble:
    """TEST DOUBLE for the YADE evaluation: closed-form phi, c of the micro-parameters.

    Linear: phi = 12 + 0.8 friction_deg + 3 rolling_eta, c = 0.9 cohesion + 20 friction_deg.
    Each line has `repeats` tests at each of STRESSES, tau = tan(phi) sigma + c plus noise of
    standard deviation noise_pa + noise_rel * sigma; replicate r uses the r-th next block of
    seeds.  It records every point it is asked for, to check bounds, counts and journal replay.
    """

    def __init__(
        self, nonlinear=False, phi_per_cohesion=0.0, noise_pa=0.0, noise_rel=0.0, seed=0,
        repeats=4, stresses=STRESSES,
    ):
        self.nonlinear, self.phi_per_cohesion = nonlinear, phi_per_cohesion
        self.noise_pa, self.noise_rel, self.seed = noise_pa, noise_rel, seed
        self.repeats, self.stresses = repeats, stresses
        self.n_tests = repeats * len(stresses)
        self.points = []
        self.batches = []
        self.replicates = []

    def response(self, p):
        f, eta, coh = p["friction_deg"], p.get("rolling_eta", 0.0), p.get("cohesion", 0.0)
        phi = 12 + 0.8 * f + 3 * eta + self.phi_per_cohesion * coh
        c = 0.9 * coh + 20 * f
        if self.nonlinear:
            phi += -0.005 * (f - 30) ** 2 + 1.5 * eta**2
            c += 0.9 * coh * 0.005 * (f - 30)
        return phi, c

    def line(self, p, replicate=0):
        phi, c = self.response(p)
        tests = []
        for sigma in self.stresses:
            for repeat in range(self.repeats):
                seed = 1 + replicate * self.repeats + repeat
                rng = noise_rng(self.seed, seed, sigma, *sorted(p.values()))
                sd = self.noise_pa + self.noise_rel * sigma
                tau = math.tan(math.radians(phi)) * sigma + c + sd * rng.standard_normal()
                tests.append({
                    "normal_stress_pa": sigma, "seed": seed, "status": TestStatus.OK,
                    "peak_shear_stress_pa": tau, "residual_shear_stress_pa": 0.8 * tau,
                })
        return LineDouble.fitted(tests)

    def __call__(self, points, replicates=None):
        replicates = replicates or [0] * len(points)
        self.batches.append([dict(p) for p in points])
        results = []
        for p, replicate in zip(points, replicates, strict=True):
            self.points.append(dict(p))
            self.replicates.append(replicate)
            results.append(self.line(p, replicate))
        return results


class ConfiguredShearDouble(AnalyticShearDouble):
    """TEST DOUBLE for calibration_run.YadeEvaluator: the analytic line of the config's point.

    c scales with material.young / 5e7, so an edited config has other failure lines, as it
    would in YADE; a line counts the config's tests per line.
    """

    def __init__(self, config, store, executor):
        super().__init__(repeats=config.shear.repeats, stresses=config.shear.normal_stresses)
        self.scale = config.material.young / 5e7
        self.failures = Counter()  # failed shear tests: the double has none

    def response(self, p):
        phi, c = super().response(p)
        return phi, c * self.scale

    def line(self, p, replicate=0):
        line = super().line(p, replicate)
        for test in line.tests:
            test["wall_time_s"] = 30.0  # as a YADE run records it: the plan counts on it
        return line
