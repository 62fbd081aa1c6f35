"""The checks that read several sections together: the cell and what fits in it (travel,
size keys, grooves, halves, geometry), the tests of a line, the Jenike procedure, the
consolidation friction, the calibration and its budget."""

import math

from yadecal.config.annular_checks import check_turns
from yadecal.config.scene_sections import _MAX_FILL, _MIN_FILL, MAX_TESTS
from yadecal.config.sections import Config
from yadecal.config.sieve_table import _row
from yadecal.schema import Invalid as _Invalid
from yadecal.schema import show as _show

MIN_SIDES_PER_DIAMETER = 5  # fewer particles across a side than this and wall effects dominate
_MIN_HEIGHT_PER_DIAMETER = 3.5  # each half of the box must hold more than a layer and a half


def _check_budget(config: Config) -> None:
    """The calibrator measures the start line and one line per parameter before it decides
    anything (calibration/decide/calibrator.py): a smaller budget could only stop there, exit 4.
    A line is its shear tests; the Jenike procedure's pre-shears are not in the budget."""
    calibration, shear = config.calibration, config.shear
    lines = 1 + len(calibration.parameters)
    need = lines * len(shear.normal_stresses) * shear.repeats
    if calibration.max_simulations < need:
        raise _Invalid("calibration.max_simulations", f"{calibration.max_simulations} is fewer "
                       f"than the shear tests of the calibration's first lines (the start "
                       f"line and one per parameter): {lines} lines x "
                       f"{len(shear.normal_stresses)} normal stresses x {shear.repeats} "
                       f"repeats = {need}; raise it to at least {need} (a calibration "
                       "converges in several times that)")


def _check_calibration(config: Config) -> None:
    calibration = config.calibration
    if calibration is None:
        return
    if config.target is None:
        raise _Invalid("target", "missing section [target], which [calibration] needs to aim at")
    _check_budget(config)
    names = {p.name for p in calibration.parameters}
    if "cohesion" in names and (clash := sorted(names & {"normal_cohesion", "shear_cohesion"})):
        raise _Invalid(
            "calibration.parameters.cohesion",
            f"sets normal_cohesion and shear_cohesion together, so it cannot be calibrated "
            f"alongside '{clash[0]}'",
        )


PRESHEAR_KEYS = ("preshear_normal_stress", "preshear_displacement", "preshear_window")


def _check_procedure(config: Config) -> None:
    shear = config.shear
    if shear.procedure != "jenike":
        for name in PRESHEAR_KEYS:
            if getattr(shear, name) is not None:
                raise _Invalid(f"shear.{name}", 'is read only by the Jenike procedure: set '
                               'shear.procedure = "jenike" or remove the key')
        return
    if shear.preshear_normal_stress is None:
        raise _Invalid("shear.preshear_normal_stress", "the Jenike procedure pre-shears at "
                       "this normal stress (Pa), above every shear.normal_stresses: set it")
    above = [s for s in shear.normal_stresses if s >= shear.preshear_normal_stress]
    if above:
        raise _Invalid("shear.normal_stresses", f"{_show(above[0])} Pa is not below "
                       f"shear.preshear_normal_stress ({_show(shear.preshear_normal_stress)} "
                       "Pa): a yield locus is sheared below its pre-shear normal stress")
    if not shear.reuse_consolidation:
        raise _Invalid("shear.reuse_consolidation", "the Jenike procedure continues one saved "
                       "pre-sheared state per seed: set it to true")
    if 2.0 * shear.steady_window() > shear.preshear_travel():
        raise _Invalid("shear.preshear_window", f"two windows of {_show(shear.steady_window())} m "
                       f"do not fit in the pre-shear travel of {_show(shear.preshear_travel())} m "
                       "(shear.preshear_displacement): shorten the window or lengthen the travel")


def _check_tests(config: Config) -> None:
    """A failure line is held in memory and run to the end: keep it a workstation's work."""
    shear = config.shear
    tests = len(shear.normal_stresses) * shear.repeats
    if tests > MAX_TESTS:
        raise _Invalid(
            "shear.repeats",
            f"{len(shear.normal_stresses)} normal stresses x {shear.repeats} repeats = {tests} "
            f"tests, more than {MAX_TESTS}; use fewer repeats or normal stresses",
        )


def _check_travel(config: Config) -> None:
    """The ring must not leave the shear plane: past half the cell's span the sheared area is
    less than half the plane, and the walls no longer hold the sample. An annular cell's
    trough turns: its travel is counted in turns (check_turns)."""
    shear, box = config.shear, config.box
    if box.annular:
        check_turns(config)
        return
    span, most = box.span(), 0.5 * box.span()
    along = "diameter" if box.circular else "length"
    if shear.initial_offset + shear.displacement > most:
        offset = (f" after an initial offset of {_show(shear.initial_offset)} m"
                  if shear.initial_offset else "")
        raise _Invalid("shear.displacement", f"{_show(shear.displacement)} m of travel"
                       f"{offset} is more than half the box {along} ({_show(span)} m): "
                       f"shear at most {_show(most - shear.initial_offset)} m (direct shear "
                       f"tests stop at 10-20% of the {along})")
    if (shear.procedure == "jenike"
            and shear.initial_offset + shear.preshear_travel() + shear.displacement > most):
        given = shear.preshear_displacement is not None
        raise _Invalid("shear.preshear_displacement" if given else "shear.displacement",
                       f"the pre-shear "
                       f"({_show(shear.preshear_travel())} m) and the shear to failure "
                       f"({_show(shear.displacement)} m) travel more than half the box {along} "
                       f"({_show(span)} m) together: shorten them to "
                       f"{_show(most - shear.initial_offset)} m in all")


_SHAPE_KEYS = {"rectangular": ("length", "width"), "circular": ("diameter",),
               "annular": ("inner_diameter", "outer_diameter")}


def _a(word: str) -> str:
    return "an" if word[0] in "aeiou" else "a"


def _check_cell(config: Config) -> None:
    """Each cell kind has its own size keys, and its two halves must each hold particles."""
    box = config.box
    for shape, keys in _SHAPE_KEYS.items():
        for key in keys:
            given = getattr(box, key) is not None
            if shape == box.shape and not given:
                raise _Invalid(f"box.{key}", f'required for box.shape = "{box.shape}"')
            if shape != box.shape and given:
                wanted = " and ".join(f"box.{k}" for k in _SHAPE_KEYS[box.shape])
                raise _Invalid(f"box.{key}", f"{_a(shape)} {shape} cell's size, not "
                               f"{_a(box.shape)} {box.shape} one's: give {wanted}, or set "
                               f'box.shape = "{shape}"')
    if config.shear.initial_offset and not box.circular:
        starts = ("the annular cell's trough turns from where it stands; remove it"
                  if box.annular else 'the rectangular box starts aligned; remove it or set '
                  'box.shape = "circular"')
        raise _Invalid("shear.initial_offset", f"the circular cell's start offset: {starts}")


def _check_grooves(config: Config) -> None:
    """Teeth a sphere can sit between, at least two of them across the cell."""
    walls = config.walls
    pitch, depth = walls.groove_pitch, walls.groove_depth
    if (pitch is None) != (depth is None):
        given, missing = ("groove_pitch", "groove_depth") if depth is None else (
            "groove_depth", "groove_pitch")
        raise _Invalid(f"walls.{missing}", f"a grooved floor and lid need walls.{given} and "
                       f"walls.{missing} together: add it, or remove walls.{given}")
    if pitch is None:
        return
    radius = config.particles.mean_radius()
    if depth > radius:
        raise _Invalid("walls.groove_depth", f"{_show(depth)} m is deeper than the mean particle "
                       f"radius ({_show(radius)} m): the spheres would fill the grooves and "
                       "shear above them; make it shallower")
    if depth > 0.5 * pitch:
        raise _Invalid("walls.groove_depth", f"{_show(depth)} m is more than half the pitch "
                       f"({_show(pitch)} m): the teeth would be steeper than their ramps")
    if pitch > 0.5 * config.box.span():
        raise _Invalid("walls.groove_pitch", f"{_show(pitch)} m leaves fewer than two teeth "
                       f"across the cell ({_show(config.box.span())} m): at most "
                       f"{_show(0.5 * config.box.span())} m")


def _check_halves(config: Config) -> None:
    """With `box.lower_height` the two halves differ: each must still hold particles."""
    box = config.box
    if box.lower_height is None:
        return  # equal halves: the height's own limit covers them
    lowest = config.particles.largest_diameter() * _MIN_HEIGHT_PER_DIAMETER / 2.0
    for name, height in (("lower", box.lower_height), ("upper", box.height - box.lower_height)):
        if height < lowest:
            raise _Invalid("box.lower_height", f"the {name} half is {_show(height)} m high, "
                           f"less than {_MIN_HEIGHT_PER_DIAMETER / 2:g} largest diameters "
                           f"({_show(lowest)} m): it holds no sample to shear")


_ACROSS = {"rectangular": "shorter side", "circular": "diameter", "annular": "annulus width"}


def _check_geometry(config: Config) -> None:
    box, particles = config.box, config.particles
    diameter = particles.largest_diameter()
    limits = {
        f"1/{MIN_SIDES_PER_DIAMETER} of the {_ACROSS[box.shape]}":
        box.narrowest() / MIN_SIDES_PER_DIAMETER,
        f"1/{_MIN_HEIGHT_PER_DIAMETER} of the height": box.height / _MIN_HEIGHT_PER_DIAMETER,
    }
    table = particles.sieve_table()
    for name, limit in limits.items():
        if diameter <= limit:
            continue
        if table is None:
            raise _Invalid(
                "particles.radius",
                f"radius too large for the box: largest diameter {diameter:g} m exceeds "
                f"{limit:g} m ({name})",
            )
        scale = f" (x size_scale {particles.size_scale:g})" if particles.size_scale != 1 else ""
        raise _Invalid(*_row(
            particles, table.largest_row, "size",
            f"the largest size, {diameter:g} m{scale}, is too large for the box: it exceeds "
            f"{limit:g} m ({name}); use a larger box or a smaller size_scale"))
    box_volume = box.area() * box.height
    # The solid volume is count times the mean particle volume by number; a sieve table's is
    # derived from the table as makeCloud follows it (mass linear in size between sieves), so
    # this is the solid fraction the poured packing has.
    particle_volume = particles.mean_volume()
    fill = particles.count * particle_volume / box_volume
    if fill > _MAX_FILL:
        most = math.floor(_MAX_FILL * box_volume / particle_volume)
        raise _Invalid(
            "particles.count",
            f"more particles than fit in the box: solid fraction {fill:.3f} > {_MAX_FILL}, "
            f"at most {most} particles fit",
        )
    if fill < _MIN_FILL:
        least = math.ceil(_MIN_FILL * box_volume / particle_volume)
        raise _Invalid(
            "particles.count",
            f"too few particles to fill the box up past the shear plane: solid fraction "
            f"{fill:.3f} < {_MIN_FILL}, at least {least} particles needed",
        )
