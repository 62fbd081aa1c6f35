"""The checks of the annular cell (box.shape = "annular", a ring shear tester): the keys only
it reads and those it cannot use, its two walls, the turns of its trough and its bars."""

import math

from yadecal.config.scene_sections import MAX_TURNS
from yadecal.config.sections import Config
from yadecal.schema import Invalid as _Invalid
from yadecal.schema import show as _show

BAR_KEYS = ("lid_bars", "floor_bars", "lid_bar_height", "floor_bar_height")
MIN_SAMPLE_PER_DIAMETER = 2  # of sample between the lid's bars and the floor's


def check_annulus(config: Config) -> None:
    """The bar keys only on an annular cell; on one, an inner wall inside the outer and none
    of what it has no use for (a split, grooves)."""
    box = config.box
    if not box.annular:
        for name in BAR_KEYS:
            if getattr(box, name) is not None:
                raise _Invalid(f"box.{name}", f"the annular cell's bars, not a {box.shape} "
                               'cell\'s: remove it, or set box.shape = "annular"')
        return
    if box.inner_diameter >= box.outer_diameter:
        raise _Invalid("box.inner_diameter", f"{_show(box.inner_diameter)} m is not below "
                       f"box.outer_diameter ({_show(box.outer_diameter)} m): the inner wall "
                       "stands inside the outer one; give the smaller diameter here")
    if box.lower_height is not None:
        raise _Invalid("box.lower_height", "the split cells' lower half: an annular cell has "
                       "no split, it is one trough sheared under the lid's bars; remove it")
    for name in ("groove_pitch", "groove_depth"):
        if getattr(config.walls, name) is not None:
            raise _Invalid(f"walls.{name}", "an annular cell's floor and lid grip the sample "
                           "with their bars (box.floor_bars, box.lid_bars), not grooves: "
                           "remove walls.groove_pitch and walls.groove_depth")


def check_turns(config: Config) -> None:
    """The trough turns, so the travel has no end but steadiness: at most MAX_TURNS turns
    of the mean circumference, the Jenike procedure's pre-shear and shear together."""
    shear, turn = config.shear, config.box.span()
    most = MAX_TURNS * turn
    turns = (f"{MAX_TURNS} turns of the mean circumference ({_show(most)} m, {_show(turn)} m "
             "a turn)")
    if shear.displacement > most:
        raise _Invalid("shear.displacement", f"{_show(shear.displacement)} m is more than "
                       f"{turns}: a shear that is not steady after {MAX_TURNS} turns will not "
                       f"become steady; shear at most {_show(most)} m")
    if shear.procedure != "jenike":
        return
    travel = shear.preshear_travel() + shear.displacement
    if travel > most:
        given = shear.preshear_displacement is not None
        raise _Invalid("shear.preshear_displacement" if given else "shear.displacement",
                       f"the pre-shear ({_show(shear.preshear_travel())} m) and the shear to "
                       f"failure ({_show(shear.displacement)} m) travel {_show(travel)} m, "
                       f"more than {turns}: a pre-shear that is not steady after {MAX_TURNS} "
                       "turns will not become steady; shorten it, or loosen "
                       "shear.preshear_tolerance")


def check_bars(config: Config) -> None:
    """The lid's and the floor's bars: each at most half the sample high, sample enough
    between them, and room for a sphere between two neighbours at the mean radius."""
    box = config.box
    if not box.annular:
        return
    largest = config.particles.largest_diameter()
    heights = {where: box.bar_height(where, largest) for where in ("lid", "floor")}
    for where, height in heights.items():
        if height > 0.5 * box.height:
            raise _Invalid(f"box.{where}_bar_height", f"the {where}'s bars, {_show(height)} "
                           f"m, are taller than half the sample (box.height "
                           f"{_show(box.height)} m): at most {_show(0.5 * box.height)} m "
                           "(lengths are in metres)")
    between = box.height - heights["lid"] - heights["floor"]
    least = MIN_SAMPLE_PER_DIAMETER * largest
    if between < least:
        given = [f"box.{w}_bar_height" for w in heights
                 if getattr(box, f"{w}_bar_height") is not None]
        raise _Invalid(given[0] if given else "box.height", f"the lid's bars "
                       f"({_show(heights['lid'])} m) and the floor's "
                       f"({_show(heights['floor'])} m) leave {_show(between)} m of sample "
                       f"between them, less than {MIN_SAMPLE_PER_DIAMETER} largest diameters "
                       f"({_show(least)} m): shorten the bars or raise box.height")
    _check_bar_counts(config, largest)


def _check_bar_counts(config: Config, largest: float) -> None:
    """A bar is one largest radius thick (yadecal/sim/cells/annular.py): at the mean radius,
    where the travel is read, a largest sphere must fit between two neighbours (nearer the
    inner wall they converge, as a tester's do, and the core between them holds less)."""
    box = config.box
    thickness = 0.5 * largest
    circumference = 2.0 * math.pi * box.mean_radius()
    for where in ("lid", "floor"):
        count = box.bars(where)
        if count == 0 or circumference / count - thickness >= largest:
            continue
        most = math.floor(circumference / (largest + thickness))
        given = getattr(box, f"{where}_bars") is not None
        shown = f"{count}" if given else f"the default {count}"
        raise _Invalid(f"box.{where}_bars", f"{shown} bars are {_show(circumference / count)} "
                       f"m apart at the mean radius ({_show(box.mean_radius())} m), each "
                       f"{_show(thickness)} m thick: the gap between neighbours is less than "
                       f"a largest diameter ({_show(largest)} m); give at most {most}, or a "
                       "wider annulus")
