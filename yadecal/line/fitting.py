"""Mohr-Coulomb failure line tau = tan(phi) * sigma + c from shear test results, by OLS."""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np
import pandas as pd
from scipy import stats

from yadecal.estimate import HasEstimate, LineEstimate, inline_estimate
from yadecal.sim.outcomes import TestStatus
from yadecal.sim.store import json_safe

CONFIDENCE = 0.95
STRENGTHS = ("peak", "residual")


class FitError(ValueError):
    """Not enough usable tests to fit a failure line."""


@dataclass(frozen=True)
class LineFit(HasEstimate):
    """A fitted failure line with its uncertainty, in the units the calibration reports."""

    estimate: LineEstimate  # phi_c_cov_deg_pa is slope_c_cov by the delta method
    phi_ci_deg: tuple[float, float]
    c_ci_pa: tuple[float, float]
    slope: float
    slope_se: float
    r2: float
    n_used: int
    n_failed: int
    n_levels: int
    spread_pa: dict[str, float]
    # Cov(slope, c): with slope_se and c_se it gives the confidence band of the line anywhere.
    slope_c_cov: float

    def predict(self, sigma) -> np.ndarray:
        return self.slope * np.asarray(sigma, dtype=float) + self.c_pa

    def confidence_band(self, sigma) -> tuple[np.ndarray, np.ndarray]:
        """95% confidence band of the mean line at ``sigma`` (nan when the fit has no dof)."""
        half = _t_crit(self.n_used) * self.estimate.tau_se(sigma)
        centre = self.predict(sigma)
        return centre - half, centre + half

    def to_dict(self) -> dict:
        return json_safe(inline_estimate(asdict(self)))


def _t_crit(n: int) -> float:
    dof = n - 2
    return float(stats.t.ppf(0.5 + CONFIDENCE / 2, dof)) if dof > 0 else math.nan


def fit_failure_line(sigma, tau, n_failed: int = 0, min_tests: int = 3) -> LineFit:
    """Least-squares line through (sigma, tau); repeats at one sigma count as separate points.

    ``n_failed`` is only recorded (and quoted in errors) so reports show how many tests were lost.
    """
    x = np.asarray(sigma, dtype=float).ravel()
    y = np.asarray(tau, dtype=float).ravel()
    if x.shape != y.shape:
        raise FitError(f"sigma has {x.size} values but tau has {y.size}")
    if not (np.isfinite(x).all() and np.isfinite(y).all()):
        raise FitError("sigma and tau must be finite")
    n = x.size
    levels = np.unique(x)
    failed_note = f" ({n_failed} failed)" if n_failed else ""
    if n < min_tests:
        raise FitError(f"{n} usable test(s){failed_note}, need at least {min_tests}")
    if levels.size < 2:
        raise FitError(
            f"{levels.size} distinct normal stress level(s){failed_note}, need at least 2"
        )

    x_mean, y_mean = x.mean(), y.mean()
    sxx = float(np.sum((x - x_mean) ** 2))
    slope = float(np.sum((x - x_mean) * (y - y_mean)) / sxx)
    c = float(y_mean - slope * x_mean)
    ss_res = float(np.sum((y - (slope * x + c)) ** 2))
    ss_tot = float(np.sum((y - y_mean) ** 2))
    r2 = 1.0 - ss_res / ss_tot if ss_tot > 0 else math.nan

    dof = n - 2
    s2 = ss_res / dof if dof > 0 else math.nan
    slope_se = math.sqrt(s2 / sxx)
    c_se = math.sqrt(s2 * (1.0 / n + x_mean**2 / sxx))
    t = _t_crit(n)

    spread = {}
    for level in levels:
        repeats = y[x == level]
        spread[str(float(level))] = float(np.std(repeats, ddof=1)) if repeats.size > 1 else math.nan

    slope_c_cov = float(-x_mean * s2 / sxx)
    return LineFit(
        estimate=LineEstimate.of_slope(slope, c, slope_se, c_se, slope_c_cov),
        phi_ci_deg=(
            math.degrees(math.atan(slope - t * slope_se)),
            math.degrees(math.atan(slope + t * slope_se)),
        ),
        c_ci_pa=(c - t * c_se, c + t * c_se),
        slope=slope,
        slope_se=slope_se,
        r2=r2,
        n_used=n,
        n_failed=int(n_failed),
        n_levels=int(levels.size),
        spread_pa=spread,
        slope_c_cov=slope_c_cov,
    )


def fit_table(tests: pd.DataFrame, strength: str, min_tests: int = 3) -> LineFit:
    """Fit the peak or residual line of a campaign table; tests not "ok" count as failed."""
    if strength not in STRENGTHS:
        raise ValueError(f"strength must be one of {STRENGTHS}, got {strength!r}")
    ok = tests["status"] == TestStatus.OK
    used = tests[ok]
    return fit_failure_line(
        used["normal_stress_pa"],
        used[f"{strength}_shear_stress_pa"],
        n_failed=int((~ok).sum()),
        min_tests=min_tests,
    )
