"""The sections of the simulated test itself: [yade], [box], [particles], [material],
[walls] and [shear], each a dataclass whose fields are its TOML keys with their checks
(yadecal.schema), so a key's name, default, check and docs are written once."""

import math
from dataclasses import dataclass, fields

from yadecal.preparation import CALIBRATABLE, PreparationSection
from yadecal.psd import SieveTable

# The sections below call the schema's checks by config-private names.
from yadecal.schema import Choice as _Choice
from yadecal.schema import Flag as _Flag
from yadecal.schema import Invalid as _Invalid
from yadecal.schema import Number as _Number
from yadecal.schema import NumberList as _NumberList
from yadecal.schema import Text as _Text
from yadecal.schema import found as _found
from yadecal.schema import key as _key

_MAX_FILL = 0.64  # random close packing: a denser cloud cannot be generated
_MIN_FILL = 0.40  # below this the settled sample does not reach far enough past the shear plane
# Limits a workstation can hold; values beyond them are typos, not experiments.
MAX_SEED = 10**9  # seed + repeat + the two +1000 reseeds stay inside YADE's C int (makeCloud)
MAX_TESTS = 10_000  # tests of one failure line (normal stresses x repeats)
MAX_JOBS = 10_000  # concurrent YADE processes: more than the tests of a line is pointless
MAX_TURNS = 5  # an annular cell's travel, in turns of its mean circumference


_POSITIVE = _Number(0, lo_open=True)
_NON_NEGATIVE = _Number(0)
_ANGLE = _Number(0, 89)
_UNIT = _Number(0, 1, lo_open=True)  # (0, 1]
_FRACTION = _Number(0, 1, hi_open=True)  # [0, 1)
_LENGTH = _Number(1e-6, 10)  # m: from a micron to a room; sizes beyond are unit mistakes


@dataclass(frozen=True, kw_only=True)
class YadeSection:
    executable: str = _key(_Text(), "yade", doc="YADE launcher to use (its interpreter and "
                           "modules are taken from it)")
    threads: int = _key(_Number(1, 1024, integer=True), 1,
                        doc="OpenMP threads per YADE process")
    timeout_s: float = _key(_Number(0, 1e7, lo_open=True), 1800.0,  # 1e7 s: four months
                            doc="wall-time limit of one YADE process", unit="s")
    engine_timings: bool = _key(
        _Flag(), False,
        doc="record YADE's time per engine and phase (settle, consolidate, shear) in "
            "result.json `phases.engine_s`, s; what is left of a phase's wall time is the "
            "script's Python")


CELL_SHAPES = ("rectangular", "circular", "annular")
DEFAULT_BARS = 8  # radial bars on an annular cell's lid and on its floor, each


@dataclass(frozen=True, kw_only=True)
class BoxSection:
    """The shear cell's kind and inner size: a rectangular split box, a circular cell (a
    Jenike cell's base ring and shear ring, a circular direct shear box), or an annular cell
    (a ring shear tester's trough and barred lid, ASTM D6773)."""

    shape: str = _key(_Choice(CELL_SHAPES), "rectangular",
                      doc='`"rectangular"`: a split box of `length` x `width`; `"circular"`: '
                          "two rings of inner `diameter`; `\"annular\"`: a ring shear cell "
                          "between `inner_diameter` and `outer_diameter` (see "
                          "[docs/simulated-test.md]"
                          "(simulated-test.md))")
    length: float | None = _key(_LENGTH, None, unit="m", default_doc="required, rectangular",
                                doc="inner size of the box in the shear direction (x)")
    width: float | None = _key(_LENGTH, None, unit="m", default_doc="required, rectangular",
                               doc="inner size of the box across the shear direction (y)")
    diameter: float | None = _key(_LENGTH, None, unit="m", default_doc="required, circular",
                                  doc="inner diameter of the circular cell's two rings")
    inner_diameter: float | None = _key(_LENGTH, None, unit="m", default_doc="required, annular",
                                        doc="the annular cell's inner wall: its diameter")
    outer_diameter: float | None = _key(_LENGTH, None, unit="m", default_doc="required, annular",
                                        doc="the annular cell's outer wall: its diameter")
    lid_bars: int | None = _key(_Number(0, 360, integer=True), None,
                                default_doc=f"{DEFAULT_BARS}, annular",
                                doc="radial bars under the annular cell's lid, evenly spaced; at "
                                    "the inner wall a largest diameter must fit between two")
    floor_bars: int | None = _key(_Number(0, 360, integer=True), None,
                                  default_doc=f"{DEFAULT_BARS}, annular",
                                  doc="radial bars on the annular cell's floor, evenly spaced (as "
                                      "`lid_bars`)")
    lid_bar_height: float | None = _key(_LENGTH, None, unit="m",
                                        default_doc="one largest particle diameter, annular",
                                        doc="how far the lid's bars reach into the sample; at most "
                                            "half of `height`")
    floor_bar_height: float | None = _key(_LENGTH, None, unit="m",
                                          default_doc="one largest particle diameter, annular",
                                          doc="how high the floor's bars stand; at most half of "
                                              "`height`, and the two bars' heights leave 2 "
                                              "largest diameters of sample between them")
    height: float = _key(_LENGTH, doc="height of both halves (rings) together; an annular "
                         "cell's sample, floor to lid", unit="m")
    lower_height: float | None = _key(
        _LENGTH, None, unit="m", default_doc="half of `height`",
        doc="height of the lower half (a Jenike cell's base ring); the shear plane is at its "
            "top; not on an annular cell, which has no split")

    @property
    def circular(self) -> bool:
        return self.shape == "circular"

    @property
    def annular(self) -> bool:
        return self.shape == "annular"

    def span(self) -> float:
        """Inner size along the shear direction, m (an annulus: its mean circumference)."""
        if self.annular:
            return math.pi * self.mean_radius() * 2.0
        return self.diameter if self.circular else self.length

    def narrowest(self) -> float:
        """The smallest inner size across the plane, m: what the spheres are counted against
        (an annulus: its width)."""
        if self.annular:
            return 0.5 * (self.outer_diameter - self.inner_diameter)
        return self.diameter if self.circular else min(self.length, self.width)

    def area(self) -> float:
        """The nominal area of the shear plane (D6128, D3080 and D6773 divide by it), m2."""
        if self.annular:
            return math.pi * (self.outer_diameter**2 - self.inner_diameter**2) / 4.0
        return math.pi * self.diameter**2 / 4.0 if self.circular else self.length * self.width

    def mean_radius(self) -> float:
        """An annulus's mean radius, m: where shear.velocity and shear.displacement are read."""
        return 0.25 * (self.inner_diameter + self.outer_diameter)

    def torque_radius(self) -> float:
        """The radius that turns the torque on an annular lid into its shear force, m: a
        uniform shear stress tau over the annulus gives T = 2 pi tau (R_o^3 - R_i^3) / 3, and
        the shear force tau x area is T over this."""
        r_o, r_i = 0.5 * self.outer_diameter, 0.5 * self.inner_diameter
        return 2.0 * (r_o**3 - r_i**3) / (3.0 * (r_o**2 - r_i**2))

    def bars(self, where: str) -> int:
        """The radial bars under the lid (`where` = "lid") or on the floor ("floor")."""
        given = getattr(self, f"{where}_bars")
        return DEFAULT_BARS if given is None else given

    def bar_height(self, where: str, largest_diameter: float) -> float:
        """How far the lid's bars reach down, or the floor's stand up, m."""
        given = getattr(self, f"{where}_bar_height")
        return largest_diameter if given is None else given

    def describe(self) -> str:
        """The cell in a few words, mm: for reports."""
        if self.annular:
            return (f"annular cell {self.inner_diameter * 1e3:.4g}-"
                    f"{self.outer_diameter * 1e3:.4g} mm across, {self.height * 1e3:.4g} mm "
                    "high")
        if self.circular:
            return (f"circular cell {self.diameter * 1e3:.4g} mm across, "
                    f"{self.height * 1e3:.4g} mm high")
        return f"box {self.length * 1e3:.4g} x {self.width * 1e3:.4g} x {self.height * 1e3:.4g} mm"

    def shear_plane(self) -> float:
        """Height of the shear plane above the floor, m."""
        return 0.5 * self.height if self.lower_height is None else self.lower_height


_MAX_SIEVE_ROWS = 1000
_SIEVE_SIZE = _LENGTH
_SIEVE_PASSING = _Number(0, 1)
DEFAULT_RADIUS_REL_FUZZ = 0.3


@dataclass(frozen=True)
class _SieveColumn:
    """A sieve table's column: an array of numbers, each passing `item`, a wrong one named
    by its row."""

    item: _Number

    def describe(self) -> str:
        return (f"an array of at most {_MAX_SIEVE_ROWS} numbers, one per sieve, each "
                f"{self.item.describe()}")

    def __call__(self, value: object, key: str) -> tuple[float, ...]:
        if not isinstance(value, list) or len(value) > _MAX_SIEVE_ROWS:
            shown = f"{len(value)} values" if isinstance(value, list) else _found(value)
            raise _Invalid(key, f"expected {self.describe()}, got {shown}")
        return tuple(self.item(item, f"{key}[{row}]") for row, item in enumerate(value))


@dataclass(frozen=True, kw_only=True)
class ParticlesSection:
    """The spheres: `count` of them, sized either uniformly (radius, radius_rel_fuzz) or by a
    lab's sieve table (psd_sizes_m with psd_passing, or psd_file), every size times
    size_scale (coarse graining)."""

    count: int = _key(_Number(1, 10**7, integer=True),  # 10 million spheres: ~20 GB in YADE
                      doc=f"number of spheres; must fill {_MIN_FILL:.0%}-{_MAX_FILL:.0%} of "
                          "the box volume")
    radius: float | None = _key(_LENGTH, None, doc="mean radius", unit="m",
                                default_doc="required, unless a sieve table")
    radius_rel_fuzz: float | None = _key(
        _FRACTION, None, default_doc=f"`{DEFAULT_RADIUS_REL_FUZZ:g}` with `radius`",
        doc="radii uniform in radius x (1 +/- fuzz); refused with a sieve table")
    density: float = _key(_POSITIVE, doc="density of the particles' solid", unit="kg/m3")
    psd_sizes_m: tuple[float, ...] | None = _key(
        _SieveColumn(_SIEVE_SIZE), None, unit="m",
        doc="the lab's sieve table instead of `radius`: its sieve sizes (diameters, "
            "increasing), given with `psd_passing`; see [docs/psd.md](psd.md)")
    psd_passing: tuple[float, ...] | None = _key(
        _SieveColumn(_SIEVE_PASSING), None,
        doc="the sieve table's cumulative mass fraction passing each of `psd_sizes_m`")
    # Once read, the table is in psd_sizes_m and psd_passing and this is None (psd_source
    # says which file it was).
    psd_file: str | None = _key(_Text(), None, doc="or the sieve table as a CSV file with the "
                                "columns size_m,passing, relative to the config")
    size_scale: float = _key(_Number(1, 1000), 1.0, doc="coarse-graining factor on every size "
                             "(radius or sieve table)")
    psd_source: str | None = None  # not a key: the psd_file the table was read from

    def sieve_table(self) -> SieveTable | None:
        """The sieve table with size_scale applied, or None for uniform sizes."""
        if self.psd_sizes_m is None:
            return None
        return SieveTable(self.psd_sizes_m, self.psd_passing).scaled(self.size_scale)

    def largest_diameter(self) -> float:
        """The largest diameter the packing can hold, m."""
        table = self.sieve_table()
        if table is not None:
            return table.largest_m
        return 2.0 * self.radius * self.size_scale * (1.0 + self.radius_rel_fuzz)

    def smallest_radius(self) -> float:
        table = self.sieve_table()
        if table is not None:
            return 0.5 * table.smallest_m
        return self.radius * self.size_scale * (1.0 - self.radius_rel_fuzz)

    def solid_volume(self) -> float:
        """Volume of all the spheres, m3: count times the mean volume by number. A table's is
        the one makeCloud's distributeMass generates (SieveTable); uniform radii's is
        computed in the order the script always computed it, to the last bit."""
        table = self.sieve_table()
        if table is not None:
            return self.count * table.mean_volume_m3()
        radius = self.radius * self.size_scale
        return self.count * 4.0 / 3.0 * math.pi * radius**3 * (1.0 + self.radius_rel_fuzz**2)

    def mean_volume(self) -> float:
        """Mean volume of a particle by number, m3."""
        return self.solid_volume() / self.count

    def mean_radius(self) -> float:
        """The radius a typical particle has, m: the mean radius of uniform sizes, and for a
        sieve table the radius of the mean particle volume."""
        if self.psd_sizes_m is None:
            return self.radius * self.size_scale
        return (3.0 * self.mean_volume() / (4.0 * math.pi)) ** (1.0 / 3.0)


@dataclass(frozen=True, kw_only=True)
class MaterialSection:
    """Contact micro-parameters, the quantities calibration adjusts."""

    young: float = _key(_POSITIVE, unit="Pa",
                        doc="contact modulus (kn = E r for two equal spheres)")
    poisson: float = _key(_UNIT, 0.3, doc="ks / kn, not the bulk Poisson ratio")
    friction_deg: float = _key(_ANGLE, doc="particle-particle friction angle", unit="deg")
    normal_cohesion: float = _key(_NON_NEGATIVE, 0.0, unit="Pa",
                                  doc="normal bond strength as a stress (force = value x "
                                      "min(r1, r2)^2); 0 = no bonds")
    shear_cohesion: float = _key(_NON_NEGATIVE, 0.0, unit="Pa",
                                 doc="shear bond strength as a stress (force as for "
                                     "`normal_cohesion`); 0 = no bonds")
    rolling_eta: float = _key(_NON_NEGATIVE, 0.0,
                              doc="rolling resistance coefficient (YADE etaRoll); 0 = none")
    rolling_stiffness: float = _key(_POSITIVE, 2.0,
                                    doc="rolling stiffness coefficient (YADE alphaKr)")


@dataclass(frozen=True, kw_only=True)
class WallsSection:
    """Particle-wall friction: friction_deg for every wall, unless overridden (None)."""

    friction_deg: float = _key(_ANGLE, 0.0, unit="deg",
                               doc="particle-wall friction angle of every wall (the wall's "
                                   "value is used, not the smaller of particle and wall)")
    lid_friction_deg: float | None = _key(
        _ANGLE, None, unit="deg", default_doc="`walls.friction_deg`",
        doc="the lid's friction (a grooved lid: set it above the particle friction)")
    floor_friction_deg: float | None = _key(_ANGLE, None, unit="deg", doc="the floor's friction",
                                            default_doc="`walls.friction_deg`")
    side_friction_deg: float | None = _key(_ANGLE, None, unit="deg",
                                           doc="friction of end walls, side walls and lips",
                                           default_doc="`walls.friction_deg`")
    groove_pitch: float | None = _key(
        _LENGTH, None, unit="m", default_doc="none: flat floor and lid",
        doc="a grooved floor and lid, as a Jenike cell's base and cover: sawtooth teeth across "
            "the shear direction, one per pitch, their steep faces against the shear; "
            "given with `groove_depth`. The wall friction keys are the cheaper alternative; "
            "not on an annular cell, whose bars grip the sample")
    groove_depth: float | None = _key(
        _LENGTH, None, unit="m", default_doc="none",
        doc="height of the grooves' teeth; at most the mean particle radius, at most half the "
            "pitch")

    def friction(self, wall: str) -> float:
        """The friction angle of the "lid", "floor" or "side" walls, degrees."""
        value = getattr(self, f"{wall}_friction_deg")
        return self.friction_deg if value is None else value


# What a calibration may adjust, each within its key's own check; "cohesion" is both.
_MATERIAL_DOMAINS = {f.name: f.metadata["check"] for f in fields(MaterialSection)}
_MATERIAL_DOMAINS["cohesion"] = _MATERIAL_DOMAINS["normal_cohesion"]
MATERIAL_PARAMETERS: tuple[str, ...] = tuple(_MATERIAL_DOMAINS)
_PREPARATION_DOMAINS = {name: next(f.metadata["check"] for f in fields(PreparationSection)
                                   if f.name == key) for name, key in CALIBRATABLE.items()}
CALIBRATION_DOMAINS = _MATERIAL_DOMAINS | _PREPARATION_DOMAINS  # every calibratable parameter's


_DROP_TRAVEL_SHARE = 0.15  # of the displacement: stop_after_peak's default travel past the peak
_PRESHEAR_WINDOWS = 5.0  # the default steadiness window: the longest pre-shear / this


@dataclass(frozen=True, kw_only=True)
class ShearSection:
    normal_stresses: tuple[float, ...] = _key(_NumberList(_POSITIVE, MAX_TESTS), unit="Pa",
                                              doc="normal stresses of the failure line")
    repeats: int = _key(_Number(1, 1000, integer=True), 1,
                        doc="samples per normal stress; repeat i uses seed `seed + i`")
    seed: int = _key(_Number(0, MAX_SEED, integer=True), 1,
                     doc="packing seed of the first repeat")
    velocity: float = _key(_POSITIVE, doc="speed of ring and lid", unit="m/s")
    displacement: float = _key(_POSITIVE, unit="m",
                               doc="travel of the ring; at most half of `box.length` or "
                                   "`box.diameter` (with the Jenike pre-shear's travel and "
                                   "`initial_offset`); an annular cell's trough: at most "
                                   f"{MAX_TURNS} turns of the mean circumference (with the "
                                   "pre-shear's)")
    initial_offset: float = _key(
        _NON_NEGATIVE, 0.0, unit="m",
        doc="the upper ring's start offset against the shear direction, as a Jenike test "
            "starts its shear ring offset so that it ends concentric; circular cell only")
    damping: float = _key(_FRACTION, 0.2, doc="YADE numerical (Cundall) damping")
    timestep_safety: float = _key(_UNIT, 0.5, doc="timestep = safety x `PWaveTimeStep()`")
    log_points: int = _key(_Number(10, 100_000, integer=True), 100,
                           doc="rows of the force log during shear")
    consolidation_unbalanced: float = _key(
        _Number(0, 1, lo_open=True, hi_open=True), 0.02,
        doc="consolidation ends below this YADE unbalanced force (and within 2% of the "
            "normal stress)")
    reuse_consolidation: bool = _key(
        _Flag(), True,
        doc="tests that differ only in cohesion continue one saved consolidated state (bonds "
            "form after consolidation); false: each test consolidates in its own run (the "
            "Jenike procedure needs true)")
    stop_after_peak: bool = _key(
        _Flag(), False,
        doc="end each shear once the shear force (interval means) has stayed below "
            "(1 - `peak_drop`) of its maximum for `peak_drop_travel`; the test then has a "
            "peak and no residual (refused with a residual target)")
    peak_drop: float = _key(_Number(0, 1, lo_open=True, hi_open=True), 0.2,
                            doc="fraction below the maximum that counts as past the peak")
    peak_drop_travel: float | None = _key(
        _POSITIVE, None, unit="m", default_doc=f"{_DROP_TRAVEL_SHARE:.0%} of `displacement`",
        doc="travel below the peak before the shear stops")
    procedure: str = _key(
        _Choice(("direct", "jenike")), "direct",
        doc='`"direct"`: each test consolidates at its own normal stress and shears; '
            '`"jenike"` (ASTM D6128): consolidate and pre-shear each seed once at '
            "`preshear_normal_stress` until the shear stress is steady, then lower that state "
            "to each normal stress and shear it to failure, the points forming a yield locus "
            "(yield_locus.json); see [docs/jenike.md](jenike.md)")
    preshear_normal_stress: float | None = _key(
        _POSITIVE, None, unit="Pa",
        doc="Jenike only, and required there: the pre-shear normal stress, above every "
            "`normal_stresses`")
    preshear_displacement: float | None = _key(
        _POSITIVE, None, unit="m", default_doc="`displacement`",
        doc="Jenike only: the longest pre-shear (`not_steady` beyond it)")
    preshear_window: float | None = _key(
        _POSITIVE, None, unit="m",
        default_doc=f"`preshear_displacement` / {_PRESHEAR_WINDOWS:g}",
        doc="Jenike only: travel of each window of the steadiness test (two must fit in the "
            "pre-shear)")
    preshear_tolerance: float = _key(
        _Number(0, 1, lo_open=True, hi_open=True), 0.05,
        doc="Jenike: the pre-shear is steady when its last two windows' mean shear stresses "
            "differ by at most this fraction")

    def drop_travel(self) -> float:
        """The travel below the peak after which stop_after_peak ends the shear, m."""
        given = self.peak_drop_travel
        return _DROP_TRAVEL_SHARE * self.displacement if given is None else given

    def preshear_travel(self) -> float:
        """The longest pre-shear of the Jenike procedure, m."""
        given = self.preshear_displacement
        return self.displacement if given is None else given

    def steady_window(self) -> float:
        """The travel of each window of the pre-shear's steadiness test, m."""
        given = self.preshear_window
        return self.preshear_travel() / _PRESHEAR_WINDOWS if given is None else given
