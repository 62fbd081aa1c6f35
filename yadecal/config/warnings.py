"""The warnings a valid config can still earn: printed, never refused."""

from yadecal.config.sections import Config
from yadecal.schema import show as _show

# ASTM D3080: the box at least 10 largest particle diameters wide and long, 6 high. A
# smaller box still runs (the tiny test scenes are smaller), but its failure line carries
# wall effects that a calibration would fold into the micro-parameters.
ASTM_SIDES_PER_DIAMETER = 10
ASTM_HEIGHT_PER_DIAMETER = 6
ASTM_MIN_DIAMETER = 0.05  # m: D3080's smallest circular box


def astm_warning(config: Config, realised_diameter: float | None = None) -> str | None:
    """A sentence for the user when the cell is smaller than ASTM D3080's proportions, in
    largest diameters: the packing's realised one when given (psd.d_max_m of a result),
    else the largest the config allows. A circular box also needs D3080's 50 mm diameter; an
    annular cell's annulus width is what holds its 10 largest diameters."""
    box = config.box
    diameter = realised_diameter or config.particles.largest_diameter()
    sides = box.narrowest() / diameter
    height = box.height / diameter
    small = box.circular and box.diameter < ASTM_MIN_DIAMETER
    if sides >= ASTM_SIDES_PER_DIAMETER and height >= ASTM_HEIGHT_PER_DIAMETER and not small:
        return None
    size = (f"{_show(box.diameter * 1e3)} mm across (D3080: 50 mm), " if small else "")
    # an annular cell's spheres are counted across its annulus (box.narrowest())
    cell = {"rectangular": "box", "circular": "cell", "annular": "annular cell's annulus"}
    return (
        f"warning: {config.source}: the {cell[box.shape]} is {size}"
        f"{sides:.1f} largest diameters across and "
        f"{height:.1f} high, below ASTM D3080's {ASTM_SIDES_PER_DIAMETER} and "
        f"{ASTM_HEIGHT_PER_DIAMETER}: wall effects are in its failure line; fine for a first "
        "look, not for a calibration of a material (see campaigns/astm.toml)"
    )


def density_friction_warning(config: Config) -> str | None:
    """A sentence for the user when a density target cannot see the friction calibrated: a
    sample poured at a fixed friction packs alike whatever the friction it is sheared at
    (benchmarks/README.md, the density study)."""
    target, calibration = config.target, config.calibration
    poured_at = config.preparation.friction_deg
    if (target is None or target.bulk_density_kg_m3 is None or calibration is None
            or poured_at is None
            or "friction_deg" not in {p.name for p in calibration.parameters}):
        return None
    return (f"warning: {config.source}: preparation.friction_deg fills every sample at "
            f"{poured_at:g} deg, so target.bulk_density_kg_m3 cannot move with friction_deg "
            "and will not identify it: remove preparation.friction_deg (and "
            "consolidate_at_friction) to fill each sample at its own friction, or calibrate "
            "preparation_friction_deg")
