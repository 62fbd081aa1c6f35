"""Draw the annular cell of campaigns/tiny_annular.toml from the walls its script builds:
from above (the trough's staves and floor bars, the lid's bars) and a section through the
axis with the lid on the sample. docs/annular-cell-geometry.png; run from the repository
root: python docs/annular_cell_geometry.py"""

from __future__ import annotations

import math
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
from matplotlib.patches import Circle, Polygon, Rectangle  # noqa: E402

from yadecal.config import load_config  # noqa: E402
from yadecal.sim.cells.annular import config_cell  # noqa: E402
from yadecal.sim.scripts import Protocol  # noqa: E402

COLORS = {"trough": "#8c8c8c", "floor_bar": "#4c72b0", "lid_bar": "#dd8452"}
MM = 1e3


def outline(stave) -> list[tuple[float, float]]:
    """The stave's outline from above, mm."""
    c, s = math.cos(stave.angle), math.sin(stave.angle)
    hx, hy = stave.half[0], stave.half[1]
    return [((stave.center[0] + c * a - s * b) * MM, (stave.center[1] + s * a + c * b) * MM)
            for a, b in ((-hx, -hy), (hx, -hy), (hx, hy), (-hx, hy))]


def kind(stave) -> str | None:
    if "_stave_" in stave.name:
        return "trough"
    if stave.name.startswith("floor_bar_"):
        return "floor_bar"
    return "lid_bar" if stave.name.startswith("lid_bar_") else None


def top_view(ax, cell) -> None:
    for stave in cell.walls:
        found = kind(stave)
        if found:
            ax.add_patch(Polygon(outline(stave), facecolor=COLORS[found], edgecolor="black",
                                 linewidth=0.4, alpha=0.5 if found == "lid_bar" else 0.9))
    for radius in (cell.inner, cell.outer):
        ax.add_patch(Circle((0.0, 0.0), radius * MM, fill=False, color="black",
                            linestyle="--", linewidth=0.8))
    reach = (cell.outer_corner + cell.wall) * MM
    ax.set_xlim(-reach, reach)
    ax.set_ylim(-reach, reach)
    ax.set_aspect("equal")
    ax.set_xlabel("x, mm")
    ax.set_title("from above: the trough's walls (grey) and floor bars (blue) turn;\n"
                 "the lid's bars (orange) are held", fontsize=8)


def side_view(ax, cell, lid_bottom: float) -> None:
    """The section y = 0: the staves and bars that cross it, the floor and the lid."""
    lift = lid_bottom - (cell.top + cell.wall + cell.lid_bar_height)
    for stave in cell.walls:
        found = kind(stave)
        x, y, z = stave.center
        if found == "trough" and abs(y) > stave.half[1]:
            continue
        if found in ("floor_bar", "lid_bar"):
            continue  # the bars lie between the section's staves: drawn as their heights
        z0 = z - stave.half[2] + (lift if stave.part == "lid" else 0.0)
        width = 2 * (stave.half[0] if abs(math.sin(stave.angle)) < 0.5 else stave.half[1])
        ax.add_patch(Rectangle(((x - 0.5 * width) * MM, z0 * MM), width * MM,
                               2 * stave.half[2] * MM,
                               facecolor="#dd8452" if stave.part == "lid" else "#8c8c8c",
                               edgecolor="black", linewidth=0.5, alpha=0.85))
    for x0 in (cell.inner, -cell.outer):   # the annulus on either side of the axis
        ax.add_patch(Rectangle((x0 * MM, 0.0), (cell.outer - cell.inner) * MM,
                               cell.floor_bar_height * MM, facecolor=COLORS["floor_bar"],
                               alpha=0.35))
        ax.add_patch(Rectangle((x0 * MM, (lid_bottom - cell.lid_bar_height) * MM),
                               (cell.outer - cell.inner) * MM, cell.lid_bar_height * MM,
                               facecolor=COLORS["lid_bar"], alpha=0.35))
    ax.set_xlim(-(cell.outer_corner + cell.wall) * MM, (cell.outer_corner + cell.wall) * MM)
    ax.set_ylim(-cell.wall * MM - 0.5, (lid_bottom + 2 * cell.wall) * MM + 1)
    ax.set_aspect("equal")
    ax.set_xlabel("x, mm")
    ax.set_ylabel("z, mm")
    ax.set_title("section through the axis, the lid on the sample; shaded: the bars' "
                 "heights", fontsize=8)


def main() -> None:
    config = load_config("campaigns/tiny_annular.toml")
    cell = config_cell(config, Protocol().min_cloud_packing)
    fig = plt.figure(figsize=(8.0, 7.5))
    top_view(fig.add_subplot(2, 1, 1), cell)
    side_view(fig.add_subplot(2, 1, 2), cell, config.box.height)
    fig.text(0.01, 0.01, f"{cell.staves('outer')} staves outside, {cell.staves('inner')} "
             f"inside; {config.box.bars('floor')} floor bars, {config.box.bars('lid')} lid bars. "
             "tau = 3 T / (2 pi (R_o^3 - R_i^3)) from the lid's torque T;\nsigma and tau over "
             "the annulus pi (R_o^2 - R_i^2)", fontsize=6.5)
    fig.tight_layout(rect=(0, 0.05, 1, 1))
    out = Path("docs/annular-cell-geometry.png")
    fig.savefig(out, dpi=130)
    print(out)


if __name__ == "__main__":
    main()
