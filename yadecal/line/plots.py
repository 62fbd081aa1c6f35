"""PNG figures for a calibration report: shear curves and failure lines."""

from __future__ import annotations

from os import PathLike

import matplotlib

matplotlib.use("Agg")  # headless: runs on cluster nodes and in CI without a display

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402

from yadecal.line.fitting import STRENGTHS, LineFit  # noqa: E402
from yadecal.sim.analysis import ShearSummary  # noqa: E402
from yadecal.sim.outcomes import TestStatus  # noqa: E402
from yadecal.sim.store import write_atomic  # noqa: E402

KPA = 1e-3
MM = 1e3
STRENGTH_COLOURS = {"peak": "tab:blue", "residual": "tab:orange"}
MAX_LEGEND_ENTRIES = 12


def _save(fig, path: str | PathLike[str]) -> None:
    try:
        save_figure(fig, path)
    finally:
        plt.close(fig)


def save_figure(figure, path: str | PathLike[str]) -> None:
    """A PNG written atomically: a kill while plotting never leaves a truncated image."""
    write_atomic(path, lambda tmp: figure.savefig(tmp, dpi=120, format="png"))


def mark(ax, x, y, marker: str, colour: str, size: float, label: str) -> None:
    """One labelled marker at (x, y), given in the axes' units."""
    ax.plot(x, y, marker, color=colour, markersize=size, label=label)


def plot_shear_curve(
    log: pd.DataFrame, summary: ShearSummary, path: str | PathLike[str], title: str = ""
) -> None:
    """Shear and normal stress against displacement, to eyeball peak, residual and servo."""
    disp = log["shear_displacement_m"].to_numpy(dtype=float) * MM
    fig, ax = plt.subplots(figsize=(7, 4.5))
    ax.plot(disp, log["shear_stress_pa"] * KPA, color="tab:blue", label="shear stress")
    ax.plot(disp, log["normal_stress_pa"] * KPA, color="tab:green", label="normal stress")
    ax.axhline(
        summary.normal_stress_pa * KPA,
        color="tab:green",
        linestyle="--",
        linewidth=1,
        label=f"target normal {summary.normal_stress_pa * KPA:.3g} kPa",
    )
    if summary.residual_window_m is not None:  # None: stopped after the peak
        start, end = summary.residual_window_m
        ax.axvspan(
            start * MM,
            end * MM,
            color="tab:orange",
            alpha=0.15,
            label=f"residual window, mean {summary.residual_shear_stress_pa * KPA:.3g} kPa",
        )
    peak_kpa = summary.peak_shear_stress_pa * KPA
    mark(ax, summary.peak_displacement_m * MM, peak_kpa, "v", "tab:red", 9,
         f"peak {peak_kpa:.3g} kPa")
    ax.set_xlabel("shear displacement [mm]")
    ax.set_ylabel("stress [kPa]")
    ax.set_xlim(left=0)
    if title:
        ax.set_title(title)
    ax.legend(fontsize="small")
    ax.grid(alpha=0.3)
    fig.tight_layout()
    _save(fig, path)


def _fit_label(strength: str, fit: LineFit) -> str:
    def pm(se: float, fmt: str) -> str:
        return f" ± {se:{fmt}}" if np.isfinite(se) else ""

    return (
        f"{strength}: φ = {fit.phi_deg:.1f}°{pm(fit.phi_se_deg, '.1f')}, "
        f"c = {fit.c_pa * KPA:.2f}{pm(fit.c_se_pa * KPA, '.2f')} kPa (R² = {fit.r2:.3f})"
    )


def _plot_strength(ax, ok: pd.DataFrame, strength: str, fit: LineFit | None,
                   sigma_line: np.ndarray) -> None:
    """One strength's tests, its per-level means with their spread and, when fitted, its
    line with the 95% band."""
    column = f"{strength}_shear_stress_pa"
    colour = STRENGTH_COLOURS[strength]
    ax.plot(
        ok["normal_stress_pa"] * KPA,
        ok[column] * KPA,
        "o",
        color=colour,
        alpha=0.4,
        markersize=4,
        label=f"{strength} tests",
    )
    by_level = ok.groupby("normal_stress_pa")[column].agg(["mean", "std"])
    ax.errorbar(
        by_level.index.to_numpy() * KPA,
        by_level["mean"] * KPA,
        yerr=by_level["std"].fillna(0.0) * KPA,
        fmt="s",
        color=colour,
        capsize=4,
        markersize=6,
    )
    if fit is None:
        return
    ax.plot(
        sigma_line * KPA,
        fit.predict(sigma_line) * KPA,
        color=colour,
        label=_fit_label(strength, fit),
    )
    lo, hi = fit.confidence_band(sigma_line)
    if np.isfinite(lo).all() and np.isfinite(hi).all():
        ax.fill_between(sigma_line * KPA, lo * KPA, hi * KPA, color=colour, alpha=0.2)


def plot_failure_line(
    tests: pd.DataFrame,
    fits: dict[str, LineFit],
    path: str | PathLike[str],
    target: tuple[float, float] | None = None,
) -> None:
    """Tests, per-level means and fitted lines with 95% bands; ``target`` is (phi_deg, c_pa)."""
    unknown = set(fits) - set(STRENGTHS)
    if unknown:
        raise ValueError(f"unknown strength(s) {sorted(unknown)}, expected {STRENGTHS}")
    ok = tests[tests["status"] == TestStatus.OK]
    sigma_max = float(ok["normal_stress_pa"].max()) if len(ok) else 1.0
    sigma_line = np.linspace(0.0, 1.1 * sigma_max, 100)

    fig, ax = plt.subplots(figsize=(7, 5))
    for strength in STRENGTHS:
        _plot_strength(ax, ok, strength, fits.get(strength), sigma_line)

    if target is not None:
        phi_deg, c_pa = target
        ax.plot(
            sigma_line * KPA,
            (np.tan(np.radians(phi_deg)) * sigma_line + c_pa) * KPA,
            "k--",
            linewidth=1,
            label=f"target: φ = {phi_deg:.1f}°, c = {c_pa * KPA:.2f} kPa",
        )

    ax.set_xlabel("normal stress σ [kPa]")
    ax.set_ylabel("shear stress τ [kPa]")
    ax.set_xlim(left=0)
    ax.legend(fontsize="small", loc="upper left")
    ax.grid(alpha=0.3)
    fig.tight_layout()
    _save(fig, path)


def torque_axis(ax, log: pd.DataFrame) -> bool:
    """A turning cell's lid torque on a right-hand axis beside the shear stress (kPa): the
    two are proportional (tau = 3 T / (2 pi (R_o^3 - R_i^3))), their ratio read off the log.
    Whether there was one to draw."""
    if "lid_torque_nm" not in log.columns:
        return False
    sheared = log["shear_stress_pa"].abs() > 0.0
    if not sheared.any():
        return False
    per_pa = float(np.median(log["lid_torque_nm"][sheared] / log["shear_stress_pa"][sheared]))
    ax.secondary_yaxis("right", functions=(lambda kpa: kpa / KPA * per_pa,
                                           lambda nm: nm / per_pa * KPA)).set_ylabel(
        "lid torque [N m]")
    return True


def plot_curves(logs: dict[str, pd.DataFrame], path: str | PathLike[str]) -> None:
    """All shear curves of a campaign on one axis, coloured by each log's median normal stress.

    The colour comes from the logged normal stress rather than the label, so it works whatever
    the labels look like.
    """
    if not logs:
        raise ValueError("no shear curves to plot")
    sigma = {label: float(np.median(log["normal_stress_pa"])) for label, log in logs.items()}
    lo, hi = min(sigma.values()), max(sigma.values())
    norm = plt.Normalize(lo * KPA, hi * KPA if hi > lo else lo * KPA + 1.0)
    cmap = plt.get_cmap("viridis")

    fig, ax = plt.subplots(figsize=(7, 4.5))
    for label, log in logs.items():
        ax.plot(
            log["shear_displacement_m"] * MM,
            log["shear_stress_pa"] * KPA,
            color=cmap(norm(sigma[label] * KPA)),
            linewidth=1.2,
            label=label,
        )
    torqued = torque_axis(ax, next(iter(logs.values())))
    fig.colorbar(
        plt.cm.ScalarMappable(norm=norm, cmap=cmap), ax=ax, label="median normal stress [kPa]",
        pad=0.15 if torqued else 0.05,
    )
    ax.set_xlabel("shear displacement [mm]")
    ax.set_ylabel("shear stress [kPa]")
    ax.set_xlim(left=0)
    if len(logs) <= MAX_LEGEND_ENTRIES:
        ax.legend(fontsize="x-small")
    ax.grid(alpha=0.3)
    fig.tight_layout()
    _save(fig, path)
