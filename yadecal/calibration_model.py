"""One local model of every shear test measured so far: tau = a(u) + b(u) * sigma.

A failure line of an affordable scene is noisier than the effect of one perturbation, so two
lines compared on their own decide on noise.  Fitting every test (every point, seed and normal
stress) with a and b linear in the scaled parameters u near a centre pools them: a test anywhere
near sharpens phi, c, the Jacobian d(phi, c)/du and their covariances together, and the noise
per test comes from the residuals of all of them.  Tests far from the centre count less (a
Gaussian locality weight), because the response curves (friction saturates).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

LOCALITY = 0.25  # scaled distance at which a test's weight falls to exp(-1/2)
RELATIVE_NOISE_FLOOR = 1e-9  # a noise-free double still gets finite, tiny standard errors
MIN_SPREAD = 1e-9  # a parameter the weighted tests do not vary is not in the model
DEG = 180.0 / math.pi


@dataclass(frozen=True)
class LocalFit:
    """Weighted least squares of tau on [1, du, s, s du] with s = sigma / sigma_ref.

    coefficients = [a0, a_1..a_m, b0, b_1..b_m] for the parameters in `columns`; a is the
    cohesion intercept in Pa, b / sigma_ref the slope tan(phi).
    """

    center: np.ndarray
    columns: tuple[int, ...]
    sigma_ref: float
    coefficients: np.ndarray
    covariance: np.ndarray
    gram: np.ndarray  # X^T W X, to predict the covariance after more tests
    noise_sd_pa: float  # standard deviation of one test's tau; nan without residual dof
    dof: int
    n_tests: int
    effective_tests: float  # sum of the locality weights

    @property
    def n_parameters(self) -> int:
        return len(self.center)

    def _row(self, u: np.ndarray, s: float) -> np.ndarray:
        du = (np.asarray(u, dtype=float) - self.center)[list(self.columns)]
        return np.concatenate([[1.0], du, [s], s * du])

    def macros(self, u) -> np.ndarray:
        """(phi_deg, c_pa) of the model at u."""
        c = self._row(u, 0.0) @ self.coefficients
        slope = (self._row(u, 1.0) @ self.coefficients - c) / self.sigma_ref
        return np.array([math.degrees(math.atan(slope)), c])

    def macro_gradient(self, u) -> np.ndarray:
        """d(phi_deg, c_pa)/d(coefficients) at u: the delta method's rows."""
        c_row = self._row(u, 0.0)
        b_row = self._row(u, 1.0) - c_row
        slope = b_row @ self.coefficients / self.sigma_ref
        return np.vstack([DEG / (1.0 + slope**2) * b_row / self.sigma_ref, c_row])

    def macro_covariance(self, u) -> np.ndarray:
        gradient = self.macro_gradient(u)
        return gradient @ self.covariance @ gradient.T

    def macro_se(self, u) -> np.ndarray:
        return np.sqrt(np.clip(np.diag(self.macro_covariance(u)), 0.0, None))

    def _jacobian_rows(self) -> tuple[np.ndarray, np.ndarray]:
        """Linear maps from the coefficients to the phi and c rows of the Jacobian at the centre."""
        m, p = len(self.columns), len(self.coefficients)
        slope = self.coefficients[m + 1] / self.sigma_ref
        phi_map = np.zeros((m, p))
        phi_map[:, m + 2:] = np.eye(m) * DEG / (1.0 + slope**2) / self.sigma_ref
        c_map = np.zeros((m, p))
        c_map[:, 1:m + 1] = np.eye(m)
        return phi_map, c_map

    def jacobian(self) -> np.ndarray:
        """d(phi_deg, c_pa)/du at the centre; nan in the columns of parameters not in the model."""
        jacobian = np.full((2, self.n_parameters), np.nan)
        phi_map, c_map = self._jacobian_rows()
        jacobian[0, list(self.columns)] = phi_map @ self.coefficients
        jacobian[1, list(self.columns)] = c_map @ self.coefficients
        return jacobian

    def jacobian_se(self, covariance: np.ndarray | None = None) -> np.ndarray:
        """Standard errors of jacobian(), from this fit's covariance or a predicted one."""
        covariance = self.covariance if covariance is None else covariance
        se = np.full((2, self.n_parameters), np.nan)
        for row, linear in enumerate(self._jacobian_rows()):
            se[row, list(self.columns)] = np.sqrt(
                np.clip(np.diag(linear @ covariance @ linear.T), 0.0, None)
            )
        return se

    def covariance_with(self, u_rows: np.ndarray, sigma_rows: np.ndarray) -> np.ndarray:
        """The coefficients' covariance once tests at u_rows, sigma_rows are added (same noise).

        This is what the replication decision compares: the design that shrinks the
        uncertainty that matters most, before a test of it is spent.
        """
        extra = np.zeros_like(self.gram)
        for u, sigma in zip(u_rows, sigma_rows, strict=True):
            row = self._row(u, sigma / self.sigma_ref)
            extra += _locality_weight(np.asarray(u) - self.center) * np.outer(row, row)
        return self.noise_sd_pa**2 * np.linalg.pinv(self.gram + extra)


def _locality_weight(du: np.ndarray, locality: float = LOCALITY) -> np.ndarray:
    return np.exp(-0.5 * np.sum(np.atleast_2d(du) ** 2, axis=-1) / locality**2)


def fit_local_model(
    u: np.ndarray, sigma: np.ndarray, tau: np.ndarray, center: np.ndarray,
    locality: float = LOCALITY,
) -> LocalFit:
    """Fit every test (rows of u, sigma, tau) around `center`.

    A parameter enters only when the weighted tests vary it independently of those already in
    (a column that adds no rank would make its coefficients arbitrary, not uncertain).
    """
    u = np.atleast_2d(np.asarray(u, dtype=float))
    sigma, tau = np.asarray(sigma, dtype=float), np.asarray(tau, dtype=float)
    center = np.asarray(center, dtype=float)
    if not (len(u) == len(sigma) == len(tau)) or len(tau) == 0:
        raise ValueError(f"need matching, non-empty tests: {len(u)}, {len(sigma)}, {len(tau)}")
    du = u - center
    weights = _locality_weight(du, locality)
    sigma_ref = float(np.mean(sigma))
    s = sigma / sigma_ref
    root = np.sqrt(weights)

    def design(columns: list[int]) -> np.ndarray:
        return np.column_stack([np.ones_like(s), du[:, columns], s, s[:, None] * du[:, columns]])

    columns: list[int] = []
    rank = np.linalg.matrix_rank(design(columns) * root[:, None])
    for j in range(u.shape[1]):
        mean = np.average(u[:, j], weights=weights)
        spread = math.sqrt(np.average((u[:, j] - mean) ** 2, weights=weights))
        if spread <= MIN_SPREAD:
            continue
        grown = np.linalg.matrix_rank(design([*columns, j]) * root[:, None])
        if grown == rank + 2:
            columns, rank = [*columns, j], grown
    x = design(columns)
    a = x * root[:, None]
    coefficients = np.linalg.lstsq(a, tau * root, rcond=None)[0]
    residual = tau - x @ coefficients
    dof = len(tau) - x.shape[1]
    floor = (RELATIVE_NOISE_FLOOR * float(np.sqrt(np.mean(tau**2)))) ** 2
    variance = max(float(np.sum(weights * residual**2)) / dof, floor) if dof > 0 else math.nan
    gram = a.T @ a
    return LocalFit(
        center=center,
        columns=tuple(columns),
        sigma_ref=sigma_ref,
        coefficients=coefficients,
        covariance=variance * np.linalg.pinv(gram),
        gram=gram,
        noise_sd_pa=math.sqrt(variance),
        dof=dof,
        n_tests=len(tau),
        effective_tests=float(np.sum(weights)),
    )
