"""The [preparation] section: how a sample is filled before it is consolidated, standing for
the lab's own filling (a funnel's pour, a sieve's rainfall, tamped layers), and the packing a
user may ask of it. Its checks that need other sections are here too (check_preparation), so
one module holds every fact about filling."""

from __future__ import annotations

from dataclasses import dataclass

from yadecal.schema import Choice, Flag, Invalid, Number, is_number, key, show

METHODS = ("pour", "pluviate", "tamp")
LAYERED = ("pluviate", "tamp")  # the methods that fill in layers
# The keys that only one method reads: a key under another method is a mistake, not a no-op.
METHOD_KEYS = {"layers": LAYERED, "drop_height": ("pluviate",), "tamp_stress": ("tamp",)}
DENSEST_PACKING = 0.74  # solid fraction of spheres in the densest (fcc) packing
LOOSEST_SETTLED = 0.40  # below this solid fraction no packing of spheres rests under gravity
MOVABLE = ("friction_deg",)  # what a requested packing tunes, and a calibration may move
CALIBRATABLE = {f"preparation_{name}": name for name in MOVABLE}  # parameter -> key
RENAMED = {  # keys of the [shear] section that [preparation] took over
    "shear.preparation_friction_deg": "preparation.friction_deg",
    "shear.consolidate_at_preparation_friction": "preparation.consolidate_at_friction",
}


@dataclass(frozen=True)
class _Porosity(Number):
    """The porosity's check: a number outside what spheres pack says which end it passed, and
    reads a solid fraction or a percentage given for it back as the porosity it means."""

    def __call__(self, value: object, key: str) -> float:
        try:
            return super().__call__(value, key)
        except Invalid as err:
            if not is_number(value):
                raise
            if not 0 <= value <= 1:
                end = "no void fraction (a porosity is between 0 and 1)"
            elif value <= self.lo:
                end = ("at or below the porosity of the densest packing of spheres "
                       f"({show(self.lo)})")
            else:
                end = ("at or above the porosity of the loosest packing of spheres that rests "
                       f"under gravity ({show(self.hi)})")
            meant = [f"if {show(value)} is the solid fraction, write porosity = "
                     f"{show(round(1.0 - value, 6))}"] if self.contains(1.0 - value) else []
            if self.contains(value / 100.0):
                meant.append(f"give a fraction, not a percent: porosity = "
                             f"{show(round(value / 100.0, 6))}")
            raise Invalid(key, f"{show(value)} is {end}: spheres settle at a porosity in "
                          f"({show(self.lo)}, {show(self.hi)})"
                          + "".join(f"; {hint}" for hint in meant)) from err


@dataclass(frozen=True, kw_only=True)
class PreparationSection:
    method: str = key(
        Choice(METHODS), "pour",
        doc='`"pour"`: one seeded loose cloud falls under gravity and settles (a funnel\'s '
            'filling, poured in one go); `"pluviate"`: the cloud rains in `layers` from '
            "`drop_height`, a sieve's rainfall (ASTM D4253-type pluviation: a lower "
            "intensity and a higher fall pack denser); "
            '`"tamp"`: `layers` settled one at a time, each pressed by the lid to '
            "`tamp_stress` (a lab's tamped or rodded layers)")
    friction_deg: float | None = key(
        Number(0, 89), None, unit="deg", default_doc="`material.friction_deg`",
        doc="particle friction while the sample is filled and settled: lower fills denser; "
            "set it to compare every friction on the same packings (tuned when a packing is "
            "requested, then not to be given)")
    consolidate_at_friction: bool = key(
        Flag(), False,
        doc="consolidate at `friction_deg` too and switch every particle contact to the "
            "test's friction only to shear, so tests that differ in friction (or cohesion) "
            "continue one consolidated packing, and a fill's packing is not undone by a "
            "consolidation at another friction (a loose fill collapses when its friction "
            "drops: see docs/preparation.md); needs `friction_deg` or a requested packing. It "
            "does not make paired differences less noisy (measured, "
            "`benchmarks/common_consolidation.py`: ratio 0.97 [0.76, 1.24] over 16 seeds); "
            "it saves consolidations")
    layers: int | None = key(
        Number(2, 50, integer=True), None, default_doc="8",
        doc="pluviate and tamp: the number of layers the sample is filled in, equal in count; "
            "more layers stand for a lower rainfall intensity or thinner tamped lifts")
    drop_height: float | None = key(
        Number(0, 2), None, unit="m", default_doc="0.1",
        doc="pluviate: the height each layer falls onto the sample, as the sieve's height "
            "above the sample's surface in the lab; each layer enters a few radii above the "
            "sample at the speed that fall gives, so the cell's walls need not be that tall")
    tamp_stress: float | None = key(
        Number(0, lo_open=True), None, unit="Pa",
        doc="tamp, and required there: the stress the lid presses each layer with (a "
            "tamper's weight over its area)")
    porosity: float | None = key(
        _Porosity(1.0 - DENSEST_PACKING, 1.0 - LOOSEST_SETTLED, lo_open=True, hi_open=True),
        None,
        doc="a requested packing: the sample's porosity (the whole cell's, under the lid) "
            "after consolidation at the lowest normal stress (the pre-shear's in the Jenike "
            "procedure); each seed's `friction_deg` is tuned to reach it within "
            f"{100 * 0.005:g}% in density, over stored runs")
    bulk_density_kg_m3: float | None = key(
        Number(0, lo_open=True), None, unit="kg/m3",
        doc="a requested packing as a bulk density (the spheres' mass over the volume under "
            "the lid, what a lab weighs) instead of `porosity`")
    tune_friction_min_deg: float = key(
        Number(0, 89), 2.0, unit="deg",
        doc="a requested packing: the lowest preparation friction the tuning tries (the "
            "densest fill it can give; a frictionless pile settles slowly)")
    tune_friction_max_deg: float = key(
        Number(0, 89), 45.0, unit="deg",
        doc="a requested packing: the highest preparation friction the tuning tries (the "
            "loosest fill)")

    def layer_count(self) -> int:
        return 8 if self.layers is None else self.layers

    def fall_height(self) -> float:
        return 0.1 if self.drop_height is None else self.drop_height

    def requested_solid_fraction(self, particle_density: float) -> float | None:
        """The solid fraction a requested packing asks for, or None."""
        if self.porosity is not None:
            return 1.0 - self.porosity
        if self.bulk_density_kg_m3 is not None:
            return self.bulk_density_kg_m3 / particle_density
        return None


def refuse_renamed(data: dict) -> None:
    """An old key of the [shear] section is refused, naming the key that took it over: read
    silently it would be a second place for one fact, and a config with both would need a
    rule of which wins. Beside a [preparation] section that already holds the new key, or
    that tunes the preparation friction, the fix is to remove the old key, not to move it."""
    preparation = data.get("preparation")
    preparation = preparation if isinstance(preparation, dict) else {}
    requested = next((name for name in ("porosity", "bulk_density_kg_m3")
                      if name in preparation), None)
    for old, new in RENAMED.items():
        section, name = old.split(".")
        table = data.get(section)
        if not isinstance(table, dict) or name not in table:
            continue
        short = new.split(".")[1]
        if short in preparation:
            given = show_toml(preparation[short])
            raise Invalid(old, f"moved to the [preparation] section, which sets {new}"
                               f"{'' if given is None else ' = ' + given} already: remove "
                               "this key")
        if new == "preparation.friction_deg" and requested is not None:
            raise Invalid(old, f"moved to the [preparation] section as {short}, which the "
                               f"requested packing (preparation.{requested}) tunes itself: "
                               "remove this key")
        value = show_toml(table[name])
        raise Invalid(old, f"moved to the [preparation] section: write {short}"
                           f"{'' if value is None else ' = ' + value} under [preparation] "
                           "instead")


def show_toml(value: object) -> str | None:
    """A scalar as TOML writes it; None for a table or an array (not shown back)."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int | float):
        return show(value)
    return repr(value) if isinstance(value, str) else None


def check_preparation(config) -> None:
    """The preparation against the other sections: each method's keys, a requested packing
    inside what spheres can pack, and one controller for the preparation friction."""
    prep = config.preparation
    for name, methods in METHOD_KEYS.items():
        if getattr(prep, name) is not None and prep.method not in methods:
            raise Invalid(f"preparation.{name}", f"is read by method {' or '.join(methods)}, "
                          f"not by {prep.method!r}: remove it or change preparation.method")
    if prep.method == "tamp" and prep.tamp_stress is None:
        raise Invalid("preparation.tamp_stress", 'missing: method "tamp" presses each layer '
                      "with it; set it (for example to the lowest normal stress)")
    if prep.method == "tamp" and config.walls.groove_pitch is not None:
        raise Invalid("preparation.method", 'tamping presses each layer with a flat lid; a '
                      "grooved lid (walls.groove_pitch) cannot tamp yet: pluviate or pour, or "
                      "remove the grooves")
    moved = prep.porosity is not None or prep.bulk_density_kg_m3 is not None or (
        config.calibration is not None
        and any(p.name in CALIBRATABLE for p in config.calibration.parameters))
    if prep.consolidate_at_friction and prep.friction_deg is None and not moved:
        raise Invalid("preparation.consolidate_at_friction", "consolidates at "
                      "preparation.friction_deg, which is not set: set it (for example to the "
                      "lowest friction the calibration may try), request a packing, calibrate "
                      "preparation_friction_deg, or set this to false")
    if not prep.tune_friction_min_deg < prep.tune_friction_max_deg:
        raise Invalid("preparation.tune_friction_min_deg", "expected below "
                      f"preparation.tune_friction_max_deg ({show(prep.tune_friction_max_deg)})"
                      f", got {show(prep.tune_friction_min_deg)}")
    _check_request(config)


def _check_request(config) -> None:
    prep = config.preparation
    if prep.porosity is not None and prep.bulk_density_kg_m3 is not None:
        raise Invalid("preparation.bulk_density_kg_m3", "a packing is requested twice: give "
                      "preparation.porosity or this, not both")
    fraction = prep.requested_solid_fraction(config.particles.density)
    if fraction is None:
        return
    if prep.bulk_density_kg_m3 is not None and not LOOSEST_SETTLED < fraction < DENSEST_PACKING:
        solid = config.particles.density
        raise Invalid("preparation.bulk_density_kg_m3", (
            f"{show(prep.bulk_density_kg_m3)} kg/m3 is a solid fraction of {fraction:.3g} of "
            f"particles.density ({show(solid)} kg/m3); spheres settle between "
            f"{LOOSEST_SETTLED:g} and {DENSEST_PACKING:g} ({LOOSEST_SETTLED * solid:.4g} to "
            f"{DENSEST_PACKING * solid:.4g} kg/m3): check both densities"))
    named = "preparation.porosity" if prep.porosity is not None else (
        "preparation.bulk_density_kg_m3")
    if not config.shear.reuse_consolidation:
        raise Invalid(named, "is reached by tuning over stored consolidations: it needs "
                      "shear.reuse_consolidation = true")
    if prep.friction_deg is not None:
        raise Invalid("preparation.friction_deg", "the requested packing tunes the "
                      "preparation friction itself: remove this, or the request")
    calibration = config.calibration
    moved = [p.name for p in calibration.parameters if p.name in CALIBRATABLE] if (
        calibration is not None) else []
    if moved:
        raise Invalid(f"calibration.parameters.{moved[0]}", "the requested packing tunes the "
                      "preparation friction itself, so the calibration cannot move it too: "
                      "remove one of the two (a density target with this parameter moves the "
                      "preparation to the lab's density)")
