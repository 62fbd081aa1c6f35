"""The scene `yadecal init` chooses: the cell, the spheres' size (or coarse-graining factor)
and count, each by the rules the config already checks (config/: the fill range, ASTM
D3080's proportions, across an annulus's width for the annular cell), so the written config
passes them by construction. `--first-look` relaxes the proportions to the least the config
accepts, for a scene small enough to look at the cost, the noise and the reach."""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

from yadecal.calibration.init.init_lab import InitError
from yadecal.config import (
    _MAX_FILL,
    _MIN_FILL,
    ASTM_HEIGHT_PER_DIAMETER,
    ASTM_MIN_DIAMETER,
    ASTM_SIDES_PER_DIAMETER,
    DEFAULT_RADIUS_REL_FUZZ,
    MIN_SAMPLE_PER_DIAMETER,
    MIN_SIDES_PER_DIAMETER,
    BoxSection,
)
from yadecal.psd import SieveTable

FILL = (_MIN_FILL + _MAX_FILL) / 2  # midway: the count can move either way and still pass
REFERENCE_RADIUS = 0.001  # m: the shipped scenes' spheres (campaigns/tiny.toml, astm.toml)
_GRID = 1e-4  # m: a chosen cell's sizes are rounded up to a tenth of a millimetre
_MARGIN = 1.001  # so that a size exactly on the grid still rounds above the proportion
# The smallest annulus's core, in largest diameters: a narrow one (the core adds volume and no
# width; campaigns/tiny_annular.toml's is 1.8), wide enough for the inner wall's staves.
ANNULAR_CORE_DIAMETERS = 2


@dataclass(frozen=True)
class Proportions:
    """A cell's least size in largest diameters: across its narrowest inner size (an
    annulus: its width) and high; a circular cell's least diameter, m."""

    across: float
    high: float
    least_diameter: float
    name: str  # whose, as "ASTM D3080's"

    def words(self, shape: str) -> str:
        core = (f" round a core of {ANNULAR_CORE_DIAMETERS}" if shape == "annular" else "")
        wide = "wide" if shape == "annular" else "across"
        return (f"{self.name} proportions: {self.across:g} largest diameters {wide}{core}, "
                f"{self.high:g} high")


ASTM = Proportions(ASTM_SIDES_PER_DIAMETER, ASTM_HEIGHT_PER_DIAMETER, ASTM_MIN_DIAMETER,
                   "ASTM D3080's")
# --first-look: the least the config accepts (config/cross_checks: 5 across, and an annulus's
# 2 largest diameters of sample between its bars, one high each: 4, above the 3.5 of a split
# cell's halves); smallest_cell rounds up, so a written cell is just above them.
FIRST_LOOK = Proportions(MIN_SIDES_PER_DIAMETER, MIN_SAMPLE_PER_DIAMETER + 2, 0.0,
                         "a first look's")


@dataclass(frozen=True)
class Sizes:
    """The spheres' sizes at scale 1: the lab's sieve table, or uniform radii around
    REFERENCE_RADIUS (no table: the size is free, the cell and the budget set it)."""

    table: SieveTable | None

    @property
    def largest(self) -> float:
        if self.table is not None:
            return self.table.largest_m
        return 2.0 * REFERENCE_RADIUS * (1.0 + DEFAULT_RADIUS_REL_FUZZ)

    @property
    def mean_volume(self) -> float:
        if self.table is not None:
            return self.table.mean_volume_m3()
        return 4.0 / 3.0 * math.pi * REFERENCE_RADIUS**3 * (1.0 + DEFAULT_RADIUS_REL_FUZZ**2)

    @property
    def smallest_radius(self) -> float:
        if self.table is not None:
            return 0.5 * self.table.smallest_m
        return REFERENCE_RADIUS * (1.0 - DEFAULT_RADIUS_REL_FUZZ)

    def mean_diameter(self) -> float:
        return 2.0 * (3.0 * self.mean_volume / (4.0 * math.pi)) ** (1.0 / 3.0)


@dataclass(frozen=True)
class Scene:
    box: BoxSection
    sizes: Sizes
    scale: float  # the sizes' factor: size_scale with a table, radius / REFERENCE_RADIUS without
    count: int
    lab_cell: bool  # the cell's sizes were given
    first_look: bool = False  # below ASTM's proportions, as --first-look allows

    @property
    def fill(self) -> float:
        return self.count * self.sizes.mean_volume * self.scale**3 / volume(self.box)

    def sides(self) -> float:
        """Largest scaled diameters across the narrowest inner size of the cell."""
        return self.box.narrowest() / (self.sizes.largest * self.scale)

    def heights(self) -> float:
        return self.box.height / (self.sizes.largest * self.scale)


def volume(box: BoxSection) -> float:
    return box.area() * box.height


def _up(value: float) -> float:
    return round(math.ceil(value / _GRID - 1e-9) * _GRID, 7)


def _count(box: BoxSection, sizes: Sizes, scale: float) -> int:
    return math.floor(FILL * volume(box) / (sizes.mean_volume * scale**3))


def _round_scale(scale: float) -> float:
    """Three significant digits, up: the count at the rounded scale stays within budget."""
    digits = 2 - math.floor(math.log10(scale))
    return math.ceil(scale * 10**digits - 1e-9) / 10**digits


def smallest_cell(shape: str, largest: float, rule: Proportions = ASTM) -> BoxSection:
    """The smallest cell of `rule`'s proportions for spheres up to `largest` m: `across` of
    them (a circular cell at least `least_diameter`; an annulus that wide round a core of
    ANNULAR_CORE_DIAMETERS), `high` of them high."""
    side = _up(rule.across * largest * _MARGIN)
    height = _up(rule.high * largest * _MARGIN)
    if shape == "circular":
        return BoxSection(shape=shape, diameter=max(side, rule.least_diameter), height=height)
    if shape == "annular":
        core = _up(ANNULAR_CORE_DIAMETERS * largest)
        return BoxSection(shape=shape, inner_diameter=core,
                          outer_diameter=round(core + 2.0 * side, 7), height=height)
    return BoxSection(shape=shape, length=side, width=side, height=height)


def choose_scene(shape: str, cell: BoxSection | None, sizes: Sizes, budget: int,
                 first_look: bool = False) -> Scene:
    """The cell and the spheres; InitError when no scale keeps ASTM's proportions (with
    `first_look`, a first look's) within the budget of `--particles`."""
    if cell is not None:
        return _in_lab_cell(cell, sizes, budget, FIRST_LOOK if first_look else ASTM)
    scene = _in_smallest_cell(shape, sizes, 1.0)  # the sieve's sizes, or the reference's
    if scene.count <= budget:
        return scene
    if shape == "circular":  # spheres larger by s: the 50 mm cell holds s^3 fewer
        largest = ASTM_MIN_DIAMETER / ASTM_SIDES_PER_DIAMETER / sizes.largest
        scale = min(_round_scale(math.sqrt(scene.count / budget)), largest)
        scene = _in_smallest_cell(shape, sizes, scale)
        if scene.count <= budget:
            return scene
    if first_look:
        return _first_look_cell(shape, sizes, budget)
    raise InitError(f"--particles: {budget} spheres cannot fill a cell of "
                    f"{ASTM.words(shape)}, at a solid fraction of {FILL:.2f} at any size "
                    f"scale: it takes {scene.count}; raise --particles to {scene.count}, or "
                    "give --first-look for a smaller scene to look at the cost and the reach")


def _in_smallest_cell(shape: str, sizes: Sizes, scale: float) -> Scene:
    box = smallest_cell(shape, sizes.largest * scale)
    return Scene(box, sizes, scale, _count(box, sizes, scale), lab_cell=False)


def _first_look_cell(shape: str, sizes: Sizes, budget: int) -> Scene:
    """The largest cell between a first look's proportions and ASTM's, both sizes moved in
    step, that the budget fills at the spheres' own size (no 50 mm for a circular cell)."""
    def scene(share: float) -> Scene:
        rule = Proportions(FIRST_LOOK.across + share * (ASTM.across - FIRST_LOOK.across),
                           FIRST_LOOK.high + share * (ASTM.high - FIRST_LOOK.high), 0.0,
                           FIRST_LOOK.name)
        box = smallest_cell(shape, sizes.largest, rule)
        return Scene(box, sizes, 1.0, _count(box, sizes, 1.0), False, first_look=True)

    least = scene(0.0)
    if least.count > budget:
        raise InitError(f"--particles: {budget} spheres cannot fill even a cell of "
                        f"{FIRST_LOOK.words(shape)} (the least the config accepts), at a "
                        f"solid fraction of {FILL:.2f}: it takes {least.count}; raise "
                        f"--particles to {least.count}")
    low, high = 0.0, 1.0  # the share of the way to ASTM's proportions; scene(1) is too many
    for _ in range(30):
        middle = 0.5 * (low + high)
        low, high = (middle, high) if scene(middle).count <= budget else (low, middle)
    return scene(low)


def _in_lab_cell(box: BoxSection, sizes: Sizes, budget: int, rule: Proportions) -> Scene:
    """The budget fills the lab's cell: a sieve table is coarse-grained until it does (never
    below scale 1), uniform spheres are sized to it; the scaled spheres must keep `rule`'s
    proportions in it."""
    at_one = FILL * volume(box) / sizes.mean_volume
    wanted = (at_one / budget) ** (1.0 / 3.0)
    scale = _round_scale(max(wanted, 1.0) if sizes.table is not None else wanted)
    most = min(box.narrowest() / rule.across, box.height / rule.high) / sizes.largest
    if scale > most:
        across = "the annulus's width" if box.annular else "the cell's narrowest size"
        if most < 1.0 and sizes.table is not None:
            raise InitError(f"--sieve: its largest size, {sizes.largest:g} m, is more than "
                            f"1/{rule.across:g} of {across} or 1/{rule.high:g} of its height "
                            f"at scale 1 already ({rule.name} proportions): give the cell's "
                            "real sizes (in m), or a larger cell")
        least = math.ceil(at_one / most**3 * 1.01)
        hint = "" if rule is FIRST_LOOK else ", or --first-look for a first look"
        raise InitError(f"--particles: {budget} spheres fill this cell only as spheres "
                        f"{scale:g} times the {'sieve' if sizes.table else 'reference'} size, "
                        f"fewer than {rule.across:g} largest diameters across {across} or "
                        f"{rule.high:g} high ({rule.name} proportions): raise --particles to "
                        f"at least {least}, or give a smaller cell{hint}")
    count = min(_count(box, sizes, scale), budget)
    scene = Scene(box, sizes, scale, count, lab_cell=True)
    below = scene.sides() < ASTM.across or scene.heights() < ASTM.high
    return replace(scene, first_look=rule is FIRST_LOOK and below)


def with_lower_half(box: BoxSection, lower: float | None) -> BoxSection:
    return box if lower is None else replace(box, lower_height=lower)
