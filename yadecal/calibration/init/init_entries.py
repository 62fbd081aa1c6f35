"""The values of the scene `yadecal init` writes, each with the comment that says why: the
cell and spheres of init_scene, the material's start, and the shear: stresses and repeats
from the sheet, a velocity within the quasi-static bound, a travel that suits the procedure."""

from __future__ import annotations

import math

from yadecal.calibration.init.init_lab import LabFacts
from yadecal.calibration.init.init_scene import (
    ANNULAR_CORE_DIAMETERS,
    FILL,
    FIRST_LOOK,
    REFERENCE_RADIUS,
    Scene,
)
from yadecal.calibration.init.toml_writer import Entry
from yadecal.config import (
    _MAX_FILL,
    _MIN_FILL,
    ASTM_HEIGHT_PER_DIAMETER,
    ASTM_SIDES_PER_DIAMETER,
    DEFAULT_RADIUS_REL_FUZZ,
)
from yadecal.config.scene_sections import DEFAULT_BARS
from yadecal.sim.analysis import SHEAR_BAND_DIAMETERS
from yadecal.sim.runner import QUASI_STATIC_BOUND

# The tiny scene at 0.02 m/s measured an inertial number of 1.9e-3 at 10 kPa where the rule
# below, without this margin, gives 1e-3 (benchmarks/README.md, quasistatic.py): half of it.
VELOCITY_MARGIN = 0.5
YOUNG = 5e7  # Pa: the shipped scenes' contact modulus
YOUNG_PER_STRESS = YOUNG / 40e3  # ... at their highest normal stress, 40 kPa: kept above it
TRAVEL_SHARE = 0.10  # of the span: direct shear tests stop at 10-20% of it (config/cross_checks.py)
LAB_TRAVEL_MOST = 0.45  # of the span: a lab curve's travel, within the config's half
# The annular cell's travel is unlimited (its trough turns): a lab curve's is kept to a few
# turns of the mean circumference, and its pre-shear is this many steadiness windows long.
ANNULAR_TURNS_MOST = 3
PRESHEAR_WINDOWS = 8


def _digits(value: float, down: bool = False) -> float:
    """Two significant digits, rounded down when a bound must hold."""
    exponent = math.floor(math.log10(value)) - 1
    step = 10.0**exponent
    rounded = (math.floor if down else round)(value / step) * step
    return float(f"{rounded:.2g}")


def box_entries(scene: Scene, shape: str) -> list[Entry]:
    box = scene.box
    entries = [Entry("shape", shape, f"--cell {shape}")]
    if box.annular:
        return entries + _annulus_entries(scene)
    why = ("the lab's cell, as given" if scene.lab_cell else _first_look(scene)
           if scene.first_look else
           f"the smallest cell of ASTM D3080's proportions for the largest sphere "
           f"({scene.sizes.largest * scene.scale * 1e3:.3g} mm): {ASTM_SIDES_PER_DIAMETER} "
           f"largest diameters across (a circular cell at least 50 mm), "
           f"{ASTM_HEIGHT_PER_DIAMETER} high, rounded up to 0.1 mm")
    keys = ("diameter",) if box.circular else ("length", "width")
    entries += [Entry(key, getattr(box, key), f"m; {why}" if key != "width" else "m; as length")
                for key in keys]
    entries.append(Entry("height", box.height, "m; both halves together"))
    if box.lower_height is not None:
        entries.append(Entry("lower_height", box.lower_height, "m; the base ring, as given"))
    return entries


def _first_look(scene: Scene) -> str:
    return (f"--first-look: the largest cell of ASTM D3080's shape that --particles fills, "
            f"{scene.sides():.1f} largest diameters across and {scene.heights():.1f} high "
            f"(the largest sphere: {scene.sizes.largest * 1e3:.3g} mm; ASTM D3080: "
            f"{ASTM_SIDES_PER_DIAMETER} and {ASTM_HEIGHT_PER_DIAMETER}; the least a first look "
            f"takes: {FIRST_LOOK.across:g} and {FIRST_LOOK.high:g}), rounded up to 0.1 mm")


def _annulus_entries(scene: Scene) -> list[Entry]:
    """The ring shear tester's annulus: the lab's, or the smallest of ASTM D3080's
    proportions across its width (the config's ASTM warning asks them of the annulus)."""
    box, largest = scene.box, scene.sizes.largest * scene.scale
    bars = Entry("lid_bars", None, f"lid_bars, floor_bars and their heights left out: "
                 f"{DEFAULT_BARS} radial bars under the lid and {DEFAULT_BARS} on the floor, "
                 "each one largest diameter high (the config's defaults)")
    if scene.lab_cell:
        return [Entry("inner_diameter", box.inner_diameter, "m; the lab's annulus, as given"),
                Entry("outer_diameter", box.outer_diameter, "m; as given"),
                Entry("height", box.height, "m; the sample from floor to lid, as given"), bars]
    if scene.first_look:
        return [Entry("inner_diameter", box.inner_diameter, f"m; a narrow core, "
                      f"{ANNULAR_CORE_DIAMETERS} largest diameters; {_first_look(scene)}"),
                Entry("outer_diameter", box.outer_diameter, "m; the core and twice the "
                      "annulus's width (across it, as the config's ASTM warning counts)"),
                Entry("height", box.height, "m; the sample from floor to lid"), bars]
    return [
        Entry("inner_diameter", box.inner_diameter, f"m; a narrow core, "
              f"{ANNULAR_CORE_DIAMETERS} largest diameters (the largest sphere: "
              f"{largest * 1e3:.3g} mm): the smallest annulus, as the core adds volume and no "
              "width; rounded up to 0.1 mm"),
        Entry("outer_diameter", box.outer_diameter, f"m; the core and twice the annulus's "
              f"width, {ASTM_SIDES_PER_DIAMETER} largest diameters across it (ASTM D3080's "
              "proportions, which the config's ASTM warning asks of the annulus), rounded up "
              "to 0.1 mm"),
        Entry("height", box.height, f"m; the sample from floor to lid, "
              f"{ASTM_HEIGHT_PER_DIAMETER} largest diameters (ASTM D3080), rounded up to 0.1 "
              "mm"),
        bars]


def particles_entries(scene: Scene, psd_file: str | None, density: float) -> list[Entry]:
    across = "the annulus" if scene.box.annular else "the cell's narrowest size"
    size = (f"the largest scaled sphere, {scene.sizes.largest * scene.scale * 1e3:.3g} mm, is "
            f"{scene.sides():.1f} diameters across {across} and "
            f"{scene.heights():.1f} high (ASTM D3080: at least {ASTM_SIDES_PER_DIAMETER} "
            f"and {ASTM_HEIGHT_PER_DIAMETER})")
    entries = [Entry("count", scene.count,
                     f"fills the cell to a solid fraction of {scene.fill:.3f}, near {FILL:.2f}, "
                     f"midway in the config's range {_MIN_FILL:.2f}-{_MAX_FILL:.2f}, within "
                     "--particles")]
    if psd_file is not None:
        entries.append(Entry("psd_file", psd_file, "the lab's sieve table (--sieve), "
                             "relative to this file"))
        entries.append(Entry("size_scale", scene.scale,
                             "coarse graining: the least factor (at least 1) at which "
                             f"--particles fills the cell; {size}"))
    else:
        why = ("no sieve table: the size is free; the reference spheres' 1 mm"
               if scene.scale == 1 else "no sieve table: the size at which --particles fills "
               "the lab's cell" if scene.lab_cell else "no sieve table: the spheres larger "
               "than 1 mm by the least factor that fits --particles")
        entries.append(Entry("radius", round(REFERENCE_RADIUS * scene.scale, 9),
                             f"m, mean radius; {why}; {size}"))
        entries.append(Entry("radius_rel_fuzz", DEFAULT_RADIUS_REL_FUZZ,
                             "radii uniform within +/- this share: the config's default"))
    entries.append(Entry("density", density, "kg/m3, the particles' solid (--particle-density)"))
    return entries


def material_entries(facts: LabFacts, scene: Scene, density: float,
                     chosen: dict[str, tuple[dict, str]]) -> list[Entry]:
    highest = max(facts.stresses)
    young = max(YOUNG, _digits(YOUNG_PER_STRESS * highest))
    bond = chosen.get("cohesion", ({"start": 0.0}, ""))[0]["start"]
    entries = [
        Entry("young", young, f"Pa; the shipped scenes' {YOUNG:g}, or {YOUNG_PER_STRESS:g} "
              "times the highest normal stress where more (their stiffness at 40 kPa), so "
              "contacts overlap as little"),
        Entry("poisson", 0.3, "ks / kn: the config's default"),
        Entry("friction_deg", chosen["friction_deg"][0]["start"], "deg; the calibration's start"),
        Entry("normal_cohesion", bond, "Pa; the calibration's start" if bond else
              "Pa; 0: the lab's c is not above its error, so no bonds"),
        Entry("shear_cohesion", bond, "Pa; as normal_cohesion (the parameter `cohesion` "
              "sets both)"),
    ]
    if "rolling_eta" in chosen:
        entries.append(Entry("rolling_eta", chosen["rolling_eta"][0]["start"],
                             "the calibration's start"))
    return entries


def shear_entries(facts: LabFacts, scene: Scene, density: float) -> list[Entry]:
    stresses = list(facts.stresses)
    jenike = facts.key == "lab_yield_locus"
    entries = [Entry("normal_stresses", stresses, "Pa; those of the lab sheet's tests"),
               Entry("repeats", facts.repeats, "the lab's samples per normal stress" if jenike
                     else "the lab's tests per normal stress, on average")]
    if jenike:
        entries += [_procedure(scene),
                    Entry("preshear_normal_stress", float(f"{facts.preshear_pa:.6g}"),
                          "Pa; the mean of the sheet's pre-shear rows")]
    travel = _travel(facts, scene, jenike)
    entries += [_velocity(scene, min(stresses), density), travel]
    if jenike and scene.box.annular:
        entries += _preshear(scene, travel.value)
    entries += [Entry("damping", 0.2, "YADE's numerical damping: the config's default"),
                Entry("timestep_safety", 0.5, "timestep = 0.5 x PWaveTimeStep(): the config's "
                      "default, the margin every measured scene ran at")]
    return entries


def _procedure(scene: Scene) -> Entry:
    if not scene.box.annular:
        return Entry("procedure", "jenike", "the lab file is a Jenike sheet (ASTM D6128)")
    return Entry("procedure", "jenike", "the lab file is a yield-locus sheet, and on the "
                 "annular cell this is the ring shear tester's procedure (ASTM D6773): each "
                 "seed pre-sheared to a steady state at preshear_normal_stress, then each "
                 "lower normal stress sheared to failure from it (docs/jenike.md)")


def _preshear(scene: Scene, shear: float) -> list[Entry]:
    """The ring shear tester's pre-shear: its trough turns on until the shear stress is
    steady, unlimited by any wall, so the travel is that of several steadiness windows."""
    window = shear
    longest = float(f"{PRESHEAR_WINDOWS * window:.3g}")  # the window has two digits
    turns = longest / scene.box.span()
    return [Entry("preshear_window", window, "m; each window of the steadiness test as long as "
                  "a shear to failure, so that its mean shear stress averages over as much"),
            Entry("preshear_displacement", longest, f"m; the longest pre-shear, "
                  f"{PRESHEAR_WINDOWS} windows ({turns:.2g} of a turn of the mean "
                  "circumference): it ends once its last two windows agree, so from the "
                  "second window on; no half-span rule caps it on the turning trough")]


def _velocity(scene: Scene, lowest: float, density: float) -> Entry:
    """The inertial number I = v / band x d x sqrt(density / sigma) (sim.runner) within
    QUASI_STATIC_BOUND at the lowest stress, where it is largest."""
    diameter = scene.sizes.mean_diameter() * scene.scale
    band = min(SHEAR_BAND_DIAMETERS * diameter, scene.box.height)
    most = QUASI_STATIC_BOUND * band / (diameter * math.sqrt(density / lowest))
    velocity = _digits(VELOCITY_MARGIN * most, down=True)
    return Entry("velocity", velocity, f"m/s; {VELOCITY_MARGIN:g} x the velocity at which the "
                 f"inertial number reaches {QUASI_STATIC_BOUND:g} at the lowest stress "
                 f"({most:.3g} m/s; the margin: the tiny scene measured twice the estimate)")


def _travel(facts: LabFacts, scene: Scene, jenike: bool) -> Entry:
    span, annular = scene.box.span(), scene.box.annular
    if facts.travel_m is not None:
        most = ANNULAR_TURNS_MOST * span if annular else LAB_TRAVEL_MOST * span
        travel = _digits(min(facts.travel_m, most), down=True)
        limit = (f"at most {ANNULAR_TURNS_MOST} turns of the mean circumference (the trough "
                 "turns: no half-span rule)" if annular else
                 f"at most {LAB_TRAVEL_MOST:.0%} of the cell's span")
        return Entry("displacement", travel, "m; the lab curves' median travel (their residual "
                     f"is the mean over its last 20%, so the same travel), {limit}")
    if annular:  # the split cells' rule across the annulus: the same travel in diameters
        width, largest = scene.box.narrowest(), scene.sizes.largest * scene.scale
        travel = _digits(TRAVEL_SHARE * width, down=True)
        return Entry("displacement", travel, f"m along the mean circumference; "
                     f"{TRAVEL_SHARE:.0%} of the annulus's width, as the split cells' "
                     f"{TRAVEL_SHARE:.0%} of their span ({travel / largest:.2g} x the largest "
                     "diameter: past the peak); the trough turns, so no half-span rule")
    travel = _digits(TRAVEL_SHARE * span, down=True)
    what = ("each shear to failure; the pre-shear travels as much" if jenike else
            "direct shear tests stop at 10-20% of it")
    return Entry("displacement", travel, f"m; {TRAVEL_SHARE:.0%} of the cell's span: {what}")
