"""psd.png: the lab's sieve table against the size distribution the packing realised."""

from __future__ import annotations

from os import PathLike

import matplotlib

matplotlib.use("Agg")  # headless: runs on cluster nodes and in CI without a display

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.ticker import FormatStrFormatter  # noqa: E402

from yadecal.line.plots import MM, save_figure  # noqa: E402
from yadecal.psd import REPORTED_FRACTIONS, SieveTable  # noqa: E402

POINTS_PER_INTERVAL = 20  # the table is linear in size between sieves: curved on a log axis


def _table_curve(table: SieveTable) -> tuple[np.ndarray, np.ndarray]:
    sizes, passing = [], []
    for row in range(1, len(table.sizes_m)):
        sizes.append(np.linspace(table.sizes_m[row - 1], table.sizes_m[row], POINTS_PER_INTERVAL))
        passing.append(np.linspace(table.passing[row - 1], table.passing[row],
                                   POINTS_PER_INTERVAL))
    return np.concatenate(sizes), np.concatenate(passing)


def plot_psd(realised: dict, table: SieveTable | None, size_scale: float,
             path: str | PathLike[str]) -> None:
    """Cumulative mass passing against size (log axis): the table times size_scale (if the
    config has one) and the packing's curve from result.json's psd, with its d10, d50, d90."""
    fig, ax = plt.subplots(figsize=(7, 4.5))
    try:
        if table is not None:
            sizes, passing = _table_curve(table)
            scale = f" x size_scale {size_scale:g}" if size_scale != 1 else ""
            ax.plot(sizes * MM, passing, color="tab:blue", label=f"sieve table{scale}")
            ax.plot(np.array(table.sizes_m) * MM, table.passing, "o", color="tab:blue")
        curve = realised["curve"]
        ax.plot(np.array(curve["size_m"]) * MM, curve["passing"], "--", color="tab:orange",
                label=f"packing ({realised['count']} spheres)")
        for name, fraction in REPORTED_FRACTIONS.items():
            size = realised[name] * MM
            ax.plot(size, fraction, "x", color="tab:orange")
            ax.annotate(f"{name[:-2]} {size:.3g} mm", (size, fraction),
                        textcoords="offset points", xytext=(-8, 4), ha="right", fontsize=8)
        ax.set_xscale("log")
        for axis in (ax.xaxis.set_major_formatter, ax.xaxis.set_minor_formatter):
            axis(FormatStrFormatter("%g"))
        ax.set_xlabel("size (diameter), mm")
        ax.set_ylabel("cumulative mass fraction passing")
        ax.set_ylim(0.0, 1.02)
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(loc="upper left")
        ax.set_title("particle size distribution by mass")
        fig.tight_layout()
        save_figure(fig, path)
    finally:
        plt.close(fig)
