"""Jenike yield-locus evaluation (ASTM D6128, Schulze ring shear): sigma_1, sigma_c, ffc, phi_e.

A yield locus comes from pre-shearing to steady state under sigma_pre and then shearing to
failure at lower normal stresses; a seed repeats that whole procedure on a fresh packing, so the
spread between seeds is what the standard errors measure.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from yadecal.line.fitting import LineFit, fit_failure_line
from yadecal.sim.store import json_safe

CONVENTION = ("sigma_1: the smaller Mohr circle through the pre-shear point tangent to the "
              "linearised locus (Schulze)")
REPORTED = (
    "preshear_normal_stress_pa",
    "preshear_shear_stress_pa",
    "phi_lin_deg",
    "c_pa",
    "phi_e_deg",
    "sigma_1_pa",
    "sigma_c_pa",
    "ffc",
)


# A cohesion at most this fraction of the pre-shear's shear stress is the rounding noise of a
# cohesionless locus (a fit's intercept is exact to about 1e-12 of it): no unconfined strength.
ROUNDING = 1e-9
# A pre-shear point below this fraction of the locus at its normal stress is far below it: the
# steady state lies on the locus's end, so a point that low is a pre-shear that never got there.
FAR_BELOW = 0.75
# Jenike's classes of the flow function ffc = sigma_1 / sigma_c: (upper bound, name).
FLOW_CLASSES = ((1.0, "not flowing"), (2.0, "very cohesive"), (4.0, "cohesive"),
                (10.0, "easy flowing"), (math.inf, "free flowing"))


def flowability(ffc: float) -> str:
    """Jenike's class of a flow function; an infinite one (no cohesion) is free flowing."""
    if math.isnan(ffc):
        return "unknown"
    return next(name for bound, name in FLOW_CLASSES if ffc < bound or bound == math.inf)


@dataclass(frozen=True)
class MohrResult:
    """The two Mohr circles of a linearised yield locus and what they give.

    ``ffc`` is ``math.inf`` when ``sigma_c_pa`` is 0 (c <= 0: no unconfined strength, the free-
    flowing end of the scale); JSON gets null for it, and ``sigma_c_pa`` = 0 says why.
    """

    sigma_c_pa: float
    sigma_1_pa: float
    sigma_2_pa: float
    centre_pa: float
    radius_pa: float
    ffc: float
    phi_e_deg: float
    # No circle through the pre-shear point touches the locus; the limiting circle was used.
    preshear_above_yield_locus: bool
    # The pre-shear point lies below FAR_BELOW of the locus at sigma_pre (ffc then misleads).
    preshear_far_below_yield_locus: bool = False


def mohr_evaluation(
    sigma_pre: float, tau_pre: float, phi_lin_deg: float, c_pa: float
) -> MohrResult:
    """Schulze's evaluation of the linearised yield locus tau = tan(phi_lin) sigma + c.

    sigma_c is the circle through the origin tangent to the locus; sigma_1 the circle through
    the pre-shear point tangent to it. A point below the locus has two such circles, touching
    it on either side of sigma_pre: the locus ends at the pre-shear point, so the one touching
    it left of sigma_pre (the smaller) is the steady-state circle. A pre-shear point above the
    locus has no such circle: the one tangent to the locus at sigma_pre (the point lowered onto
    it) is used. A c within ROUNDING of zero is zero: sigma_c 0, ffc infinite.
    """
    if not 0.0 < phi_lin_deg < 90.0:
        raise ValueError(f"phi_lin must be between 0 and 90 degrees, got {phi_lin_deg:.6g}")
    if not (sigma_pre > 0.0 and tau_pre > 0.0):
        raise ValueError(
            f"pre-shear stresses must be positive, got sigma {sigma_pre:.6g} Pa, "
            f"tau {tau_pre:.6g} Pa"
        )
    phi = math.radians(phi_lin_deg)
    sin_phi, cos_phi = math.sin(phi), math.cos(phi)
    locus_at_pre = math.tan(phi) * sigma_pre + c_pa
    if locus_at_pre <= 0.0:
        raise ValueError(
            f"the yield locus (phi_lin {phi_lin_deg:.3g} deg, c {c_pa:.6g} Pa) has no shear "
            f"strength at the pre-shear normal stress {sigma_pre:.6g} Pa"
        )
    # A circle centred at p is tangent to the locus when its radius is p sin(phi) + c cos(phi);
    # through the pre-shear point that gives cos^2(phi) p^2 - 2 b p + const = 0, whose reduced
    # discriminant (cos(phi) locus_at_pre)^2 - (cos(phi) tau_pre)^2 is < 0 iff the point is above.
    b = sigma_pre + sin_phi * cos_phi * c_pa
    discriminant = (cos_phi * locus_at_pre) ** 2 - (cos_phi * tau_pre) ** 2
    centre = (b - math.sqrt(max(discriminant, 0.0))) / cos_phi**2
    radius = centre * sin_phi + c_pa * cos_phi
    if radius > centre:
        raise ValueError(
            f"the sigma_1 circle reaches tension (sigma_2 = {centre - radius:.6g} Pa): the "
            f"pre-shear point ({sigma_pre:.6g}, {tau_pre:.6g}) Pa is too weak for this locus"
        )
    sigma_1 = centre + radius
    cohesive = c_pa > ROUNDING * tau_pre
    sigma_c = 2.0 * c_pa * cos_phi / (1.0 - sin_phi) if cohesive else 0.0
    return MohrResult(
        sigma_c_pa=sigma_c,
        sigma_1_pa=sigma_1,
        sigma_2_pa=centre - radius,
        centre_pa=centre,
        radius_pa=radius,
        ffc=sigma_1 / sigma_c if sigma_c > 0.0 else math.inf,
        phi_e_deg=math.degrees(math.asin(radius / centre)),
        preshear_above_yield_locus=tau_pre > locus_at_pre,
        preshear_far_below_yield_locus=tau_pre < FAR_BELOW * locus_at_pre,
    )


@dataclass(frozen=True)
class SeedLocus:
    """One repeat of the whole procedure: its pre-shear point and shear-to-failure points."""

    preshear_sigma_pa: float
    preshear_tau_pa: float
    sigma_pa: tuple[float, ...]
    tau_pa: tuple[float, ...]
    seed: int | None = None  # the shear.seed of this repeat; errors and per_seed name it


@dataclass(frozen=True)
class YieldLocus:
    """The pooled evaluation of all seeds, with delete-one-seed jackknife standard errors."""

    seeds: tuple[SeedLocus, ...]
    fit: LineFit
    mohr: MohrResult
    preshear_normal_stress_pa: float
    preshear_shear_stress_pa: float
    # Keyed by REPORTED; None with one seed, nan where a replicate is infinite (ffc with c <= 0).
    standard_errors: dict[str, float] | None
    # Each seed evaluated on its own, to show which repeat pulls the pooled result.
    per_seed: tuple[dict, ...]

    def values(self) -> dict[str, float]:
        return _values(
            self.fit, self.mohr, self.preshear_normal_stress_pa, self.preshear_shear_stress_pa
        )

    def cohesive(self) -> bool:
        """c significantly above 0 (its 95% interval, when the fit has one) and above the
        rounding noise: else the locus is cohesionless and its ffc no measured number."""
        low = self.fit.c_ci_pa[0]
        return self.mohr.sigma_c_pa > 0.0 and (low > 0.0 or not math.isfinite(low))

    def flowability(self) -> str:
        """Jenike's class of the locus; a cohesionless one is free flowing."""
        return flowability(self.mohr.ffc) if self.cohesive() else "free flowing"

    def to_json(self) -> dict:
        """The REPORTED values with ``_se`` companions; non-finite numbers become null."""
        data: dict = {}
        for key, value in self.values().items():
            data[key] = value
            data[f"{key}_se"] = None if self.standard_errors is None else self.standard_errors[key]
        data.update(
            n_seeds=len(self.seeds),
            n_points=self.fit.n_used,
            r2=self.fit.r2,
            sigma_2_pa=self.mohr.sigma_2_pa,
            preshear_above_yield_locus=self.mohr.preshear_above_yield_locus,
            preshear_far_below_yield_locus=self.mohr.preshear_far_below_yield_locus,
            cohesive=self.cohesive(),
            flowability=self.flowability(),
            convention=CONVENTION,
            per_seed=list(self.per_seed),
        )
        return json_safe(data)


def evaluate_yield_locus(seeds: Sequence[SeedLocus]) -> YieldLocus:
    """One straight locus through the shear points of all seeds, at the mean pre-shear point.

    Each seed needs two distinct shear normal stresses of its own, so that it can be evaluated
    alone and every delete-one-seed replicate still has a locus.
    """
    seeds = tuple(seeds)
    if not seeds:
        raise ValueError("no seeds to evaluate")
    for index, seed in enumerate(seeds):
        _check_seed(index, seed)
    fit, mohr, sigma_pre, tau_pre = _evaluate(seeds)
    per_seed = tuple(_seed_summary(seed) for seed in seeds)
    standard_errors = None
    if len(seeds) >= 2:
        replicates = [_values(*_evaluate(seeds[:i] + seeds[i + 1 :])) for i in range(len(seeds))]
        standard_errors = _jackknife_se(replicates)
    return YieldLocus(seeds, fit, mohr, sigma_pre, tau_pre, standard_errors, per_seed)


def _check_seed(index: int, seed: SeedLocus) -> None:
    where = f"seed {seed.seed}" if seed.seed is not None else f"repeat {index + 1}"
    sigma = np.asarray(seed.sigma_pa, dtype=float)
    tau = np.asarray(seed.tau_pa, dtype=float)
    if sigma.shape != tau.shape:
        raise ValueError(
            f"{where}: {sigma.size} shear normal stresses but {tau.size} shear stresses"
        )
    pre = np.array([seed.preshear_sigma_pa, seed.preshear_tau_pa], dtype=float)
    if not (np.isfinite(sigma).all() and np.isfinite(tau).all() and np.isfinite(pre).all()):
        raise ValueError(f"{where}: stresses must be finite")
    if not (pre > 0.0).all():
        raise ValueError(
            f"{where}: pre-shear stresses must be positive, got sigma {pre[0]:.6g} Pa, "
            f"tau {pre[1]:.6g} Pa"
        )
    if not (sigma > 0.0).all():
        raise ValueError(f"{where}: shear normal stresses must be positive")
    levels = np.unique(sigma).size
    if levels < 2:
        raise ValueError(f"{where}: {levels} distinct shear normal stress(es), need at least 2")
    if sigma.max() >= seed.preshear_sigma_pa:
        raise ValueError(
            f"{where}: shear normal stress {sigma.max():.6g} Pa is not below the pre-shear "
            f"normal stress {seed.preshear_sigma_pa:.6g} Pa"
        )


def _evaluate(seeds: tuple[SeedLocus, ...]) -> tuple[LineFit, MohrResult, float, float]:
    sigma = np.concatenate([np.asarray(seed.sigma_pa, dtype=float) for seed in seeds])
    tau = np.concatenate([np.asarray(seed.tau_pa, dtype=float) for seed in seeds])
    fit = fit_failure_line(sigma, tau, min_tests=2)
    sigma_pre = float(np.mean([seed.preshear_sigma_pa for seed in seeds]))
    tau_pre = float(np.mean([seed.preshear_tau_pa for seed in seeds]))
    return fit, mohr_evaluation(sigma_pre, tau_pre, fit.phi_deg, fit.c_pa), sigma_pre, tau_pre


def _values(fit: LineFit, mohr: MohrResult, sigma_pre: float, tau_pre: float) -> dict[str, float]:
    return {
        "preshear_normal_stress_pa": sigma_pre,
        "preshear_shear_stress_pa": tau_pre,
        "phi_lin_deg": fit.phi_deg,
        "c_pa": fit.c_pa,
        "phi_e_deg": mohr.phi_e_deg,
        "sigma_1_pa": mohr.sigma_1_pa,
        "sigma_c_pa": mohr.sigma_c_pa,
        "ffc": mohr.ffc,
    }


def _seed_summary(seed: SeedLocus) -> dict:
    fit, mohr, sigma_pre, tau_pre = _evaluate((seed,))
    summary: dict = {"seed": seed.seed} | _values(fit, mohr, sigma_pre, tau_pre)
    summary["preshear_above_yield_locus"] = mohr.preshear_above_yield_locus
    summary["preshear_far_below_yield_locus"] = mohr.preshear_far_below_yield_locus
    summary["flowability"] = flowability(mohr.ffc)
    return summary


def _jackknife_se(replicates: list[dict[str, float]]) -> dict[str, float]:
    """Delete-one jackknife: sqrt((n - 1) / n * sum((theta_i - mean theta_i)^2))."""
    n = len(replicates)
    standard_errors = {}
    for key in REPORTED:
        estimates = np.array([replicate[key] for replicate in replicates], dtype=float)
        if np.isfinite(estimates).all():
            spread = float(np.sum((estimates - estimates.mean()) ** 2))
            standard_errors[key] = math.sqrt((n - 1) / n * spread)
        else:
            standard_errors[key] = math.nan
    return standard_errors
