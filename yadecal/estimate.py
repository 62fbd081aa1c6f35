"""A failure line's phi and c with their uncertainty: one type for every place that has one,
the target's TOML keys included (schema.key: a target line is read straight into it)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from yadecal.schema import Number, key

FLAT_KEYS = ("phi_deg", "c_pa", "phi_se_deg", "c_se_pa")  # an estimate's keys in the JSON files


@dataclass(frozen=True)
class LineEstimate:
    """phi and c of a line with their standard errors and covariance.

    The fit, the calibrator's evaluation and evidence, the outcome, the target and the yield
    locus all carry a line with its uncertainty: one shape, so they pass it to one another
    instead of copying four numbers field by field.
    """

    phi_deg: float = key(Number(0, 90, lo_open=True, hi_open=True), unit="deg",
                         doc="friction angle of the measured failure line")
    c_pa: float = key(Number(0), unit="Pa", doc="cohesion of the measured failure line")
    phi_se_deg: float = key(
        Number(0), 0.0, unit="deg",
        doc="standard error of the measured `phi_deg` (a lab's from its repeats; `yadecal "
            "shear` prints a simulated line's): each parameter's interval then holds the "
            "target's uncertainty too, not only that of the simulations")
    c_se_pa: float = key(Number(0), 0.0, unit="Pa", doc="standard error of `c_pa` (as "
                         "`phi_se_deg`)")
    phi_c_cov_deg_pa: float = key(
        Number(), 0.0, unit="deg Pa",
        doc="covariance of `phi_deg` and `c_pa` (a fitted line's are strongly "
            "anticorrelated); at most `phi_se_deg` x `c_se_pa` in size")

    @classmethod
    def of_slope(cls, slope: float, c_pa: float, slope_se: float, c_se_pa: float,
                 slope_c_cov: float) -> LineEstimate:
        """The estimate of a line fitted as tau = slope * sigma + c, phi = atan(slope)."""
        return cls(math.degrees(math.atan(slope)), c_pa, phi_error_deg(slope, slope_se),
                   c_se_pa, phi_error_deg(slope, slope_c_cov))

    def tau_se(self, sigma) -> np.ndarray:
        """Standard error of the line's tau at `sigma` (the width of its band), by the delta
        method back from phi to the slope."""
        per_deg = math.radians(1.0) * (1.0 + math.tan(math.radians(self.phi_deg)) ** 2)
        slope_se, slope_c_cov = per_deg * self.phi_se_deg, per_deg * self.phi_c_cov_deg_pa
        sigma = np.asarray(sigma, dtype=float)
        var = self.c_se_pa**2 + (sigma * slope_se) ** 2 + 2.0 * sigma * slope_c_cov
        return np.sqrt(np.clip(var, 0.0, None))

    def flat(self) -> dict[str, float]:
        """phi, c and their standard errors under the keys the JSON files have always had."""
        return {key: getattr(self, key) for key in FLAT_KEYS}


def phi_error_deg(slope: float, slope_error: float) -> float:
    """A slope's standard error, or its covariance with c, as phi's (deg) by the delta method."""
    return math.degrees(slope_error / (1.0 + slope**2))


class HasEstimate:
    """Read access to the `estimate` of a type that holds one, as its own phi and c."""

    estimate: LineEstimate

    @property
    def phi_deg(self) -> float:
        return self.estimate.phi_deg

    @property
    def c_pa(self) -> float:
        return self.estimate.c_pa

    @property
    def phi_se_deg(self) -> float:
        return self.estimate.phi_se_deg

    @property
    def c_se_pa(self) -> float:
        return self.estimate.c_se_pa


def inline_estimate(record: dict) -> dict:
    """An asdict() record with its "estimate" as flat keys in its place: the files' layout."""
    flat: dict = {}
    for name, value in record.items():
        flat |= {k: value[k] for k in FLAT_KEYS} if name == "estimate" else {name: value}
    return flat
