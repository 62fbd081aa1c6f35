"""Render YADE scripts from the Jinja templates, with every config value as a Python literal.

The `py` filter is the only way a value reaches a script: it accepts numbers, booleans,
None, strings and lists of those, and writes `repr()` of them, so no config text can ever
become code in a simulation script.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from importlib import resources

import jinja2

from yadecal import __version__
from yadecal.config import Config, ParticlesSection
from yadecal.psd import CURVE_POINTS
from yadecal.sim.cells import cell_values
from yadecal.sim.log_columns import force_log_columns
from yadecal.sim.outcomes import FailureKind

SHEAR_TEMPLATE = "shear_test.py.j2"  # the phases; each cell kind is a part of its own (cells)
GRAVITY = 9.81  # m/s2: the scripts' (rendered into them) and the estimates'
REFERENCE_TIMESTEP_SAFETY = 0.5  # the default shear.timestep_safety; budgets are set for it


@dataclass(frozen=True)
class Protocol:
    """Numerical settings of the test protocol that users rarely need to change."""

    settle_damping: float = 0.8
    settle_energy_ratio: float = 1e-3
    settle_max_steps: int = 400_000
    consolidate_rel_tol: float = 0.02
    consolidate_unbalanced: float = 0.02
    consolidate_max_steps: int = 300_000
    cloud_packing: float = 0.3
    min_cloud_packing: float = 0.18
    servo_gain: float = 0.3
    consolidate_max_speed: float = 0.05
    shear_max_speed: float = 0.02
    check_every: int = 200
    servo_tune_every: int = 10
    servo_integral_steps: int = 200  # integral time of the lid servo during shear, steps
    explosion_factor: float = 10.0

    @classmethod
    def for_config(cls, config: Config) -> Protocol:
        """Servo speed limits follow the shear velocity so the lid keeps up with dilation;
        step budgets follow the timestep, so a retry at a quarter of the timestep gets four
        times the steps to cover the same simulated time (not a spurious not_settled)."""
        velocity = config.shear.velocity
        steps = REFERENCE_TIMESTEP_SAFETY / config.shear.timestep_safety
        return cls(
            consolidate_unbalanced=config.shear.consolidation_unbalanced,
            consolidate_max_speed=10.0 * velocity,
            shear_max_speed=10.0 * velocity,
            settle_max_steps=math.ceil(cls.settle_max_steps * steps),
            consolidate_max_steps=math.ceil(cls.consolidate_max_steps * steps),
        )


def preparation_friction_deg(config: Config) -> float:
    """The friction of the particles while the sample is filled and settled."""
    prepared = config.preparation.friction_deg
    return config.material.friction_deg if prepared is None else prepared


def drop_speed(preparation) -> float:
    """The speed a pluviated layer enters at, of a free fall from the drop height, m/s; a
    tamped layer is placed at rest."""
    if preparation.method != "pluviate":
        return 0.0
    return math.sqrt(2.0 * GRAVITY * preparation.fall_height())


def consolidation_friction_deg(config: Config) -> float:
    """The friction of the particles while they are consolidated under the normal stress."""
    if config.preparation.consolidate_at_friction:
        return preparation_friction_deg(config)
    return config.material.friction_deg


def python_literal(value: object) -> str:
    """Render a value as a Python literal; refuse anything that is not plain data."""
    if isinstance(value, jinja2.Undefined):  # a template variable the caller did not pass
        value._fail_with_undefined_error()  # UndefinedError naming it, not "refusing ..."
    # The base type's repr, never the value's own: a subclass (numpy.float64, an IntEnum, a
    # str with its own __repr__) would otherwise write whatever its repr returns as code.
    if value is None or isinstance(value, bool):  # bool cannot be subclassed
        return repr(value)
    if isinstance(value, int):
        return int.__repr__(value)
    if isinstance(value, str):
        return str.__repr__(value)
    if isinstance(value, float):
        if not math.isfinite(value):
            raise ValueError(f"refusing to render non-finite number {value!r} into a script")
        return float.__repr__(value)
    if isinstance(value, list | tuple):
        return "[" + ", ".join(python_literal(item) for item in value) + "]"
    raise TypeError(f"refusing to render {type(value).__name__} into a script")


def _environment() -> jinja2.Environment:
    loader = jinja2.FunctionLoader(
        lambda name: resources.files("yadecal.templates").joinpath(name).read_text()
    )
    env = jinja2.Environment(
        loader=loader,
        undefined=jinja2.StrictUndefined,
        keep_trailing_newline=True,
        autoescape=False,
    )
    env.filters["py"] = python_literal
    return env


def _sizes(particles: ParticlesSection) -> dict:
    """RADIUS and FUZZ, or PSD_SIZES and PSD_PASSING (the other pair None), size_scale applied."""
    table = particles.sieve_table()
    if table is None:
        return {"radius": particles.radius * particles.size_scale,
                "fuzz": particles.radius_rel_fuzz, "psd_sizes": None, "psd_passing": None}
    return {"radius": None, "fuzz": None, "psd_sizes": table.sizes_m, "psd_passing": table.passing}


def _config_values(config: Config) -> dict:
    """The template's values that follow from the config alone."""
    return {
        "preshear_travel": config.shear.preshear_travel(),
        "preshear_window": config.shear.steady_window(),
        "box": config.box,
        "particles": config.particles,
        **_sizes(config.particles),
        "r_max": 0.5 * config.particles.largest_diameter(),
        "r_min": config.particles.smallest_radius(),
        "r_mean": config.particles.mean_radius(),
        "solid_volume": config.particles.solid_volume(),
        "gravity": GRAVITY,
        "psd_curve_points": CURVE_POINTS,
        "material": config.material,
        "friction_rad": math.radians(config.material.friction_deg),
        "preparation_friction_rad": math.radians(preparation_friction_deg(config)),
        "consolidation_friction_rad": math.radians(consolidation_friction_deg(config)),
        "lid_friction_rad": math.radians(config.walls.friction("lid")),
        "floor_friction_rad": math.radians(config.walls.friction("floor")),
        "side_friction_rad": math.radians(config.walls.friction("side")),
        "shear": config.shear,
        "preparation": config.preparation,
        "layers": config.preparation.layer_count(),
        "drop_speed": drop_speed(config.preparation),
        "peak_drop_travel": config.shear.drop_travel(),
        "engine_timings": config.yade.engine_timings,
    }


def render_shear_script(
    config: Config,
    normal_stress: float | None,
    seed: int,
    mode: str = "test",
    sample_file: str = "sample.json",
    own_sample: bool = True,
    protocol: Protocol | None = None,
    consolidated_file: str | None = None,
    presheared_file: str | None = None,
) -> str:
    """The YADE script of one shear test (mode "test"), of a sample preparation ("prepare"),
    of a consolidation ("consolidate": saves the loaded scene to `consolidated_file`, from
    which a test with that file continues) or of the Jenike procedure's pre-shear
    ("preshear": continues `consolidated_file`, saves `presheared_file`).

    A script holds only the values of the phases its mode runs: a preparation has no
    normal stress (pass None), cohesion, test friction or shear settings, a consolidation
    and a pre-shear no cohesion (bonds form in the test), so the stages that tests share
    hash the same whatever those values are."""
    jenike_procedure = config.shear.procedure == "jenike"
    if mode not in ("test", "prepare", "consolidate") + (("preshear",) if jenike_procedure else ()):
        raise ValueError(f"unknown script mode {mode!r}")
    if normal_stress is None and mode != "prepare":
        raise ValueError(f"a {mode!r} script needs a normal stress")
    protocol = protocol or Protocol.for_config(config)
    return (
        _environment()
        .get_template(SHEAR_TEMPLATE)
        .render(
            yadecal_version=__version__,
            mode=mode,
            sample_file=sample_file,
            own_sample=own_sample,
            consolidated_file=consolidated_file,
            jenike_procedure=jenike_procedure,
            presheared_file=presheared_file,
            seed=int(seed),
            **_config_values(config),
            **cell_values(config, protocol),
            normal_stress=None if normal_stress is None else float(normal_stress),
            protocol=protocol,
            log_columns=force_log_columns(config.box.shape),
            failure_kinds=FailureKind,
        )
    )
