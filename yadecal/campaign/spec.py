"""A campaign file read into a Campaign: its base config, its design and one config per point.

`parse_campaign` checks everything a campaign can get wrong before anything runs: the file's
own keys, the base (a config file beside it or an inline [base] table), the [design] (see
designs), every point's config (each through parse_config, a mistake named by the design key
that caused it) and the [executor] (a config's rules, taken from the base when the campaign
has none). It renders nothing and runs nothing; campaign.plan turns a Campaign into tests.
"""

from __future__ import annotations

import copy
from dataclasses import dataclass
from pathlib import Path

from yadecal.campaign.designs import Design, LatinHypercube, Point, parse_design
from yadecal.config import (
    Config,
    ExecutorSection,
    check_timeout_fits_workers,
    load_config,
    parse_config,
    parse_executor,
)
from yadecal.schema import ConfigError, found, read_toml, reading, refuse_unknown

MAX_CAMPAIGN_TESTS = 100_000  # each is planned (script rendered, key hashed) before any runs
CAMPAIGN_KEYS = ("base", "design", "executor")
# The sections that define the simulated test; the others do not change a result.
DESIGN_SECTIONS = ("box", "particles", "material", "walls", "shear")
COHESION = "material.cohesion"  # sets both bond strengths, as calibration.parameters.cohesion


@dataclass(frozen=True)
class Campaign:
    source: str
    base: Config
    design: Design
    points: tuple[Point, ...]
    configs: tuple[Config, ...]  # one per point, each validated by parse_config
    executor: ExecutorSection

    @property
    def parameters(self) -> tuple[str, ...]:
        return self.design.parameters


def describe(point: Point) -> str:
    return ", ".join(f"{key} = {value:g}" for key, value in point.items())


def load_campaign(path: str | Path) -> Campaign:
    """Read and validate a campaign file and every config it makes, running nothing."""
    return parse_campaign(read_toml(path), str(path), Path(path).parent)


def parse_campaign(data: dict, source: str, directory: Path) -> Campaign:
    """`directory` is where a `base = "file.toml"` is looked up (the campaign file's)."""
    with reading(source):
        refuse_unknown(data, "", CAMPAIGN_KEYS)
    base = _base(data, source, directory)
    if "design" not in data:
        raise ConfigError(source, "design", "missing required table [design] with kind = "
                                            "'grid', 'lhs' or 'one_at_a_time'")
    chosen = parse_design(data["design"], source, _numeric_keys(base))
    base_data = base.to_dict()
    if isinstance(chosen, LatinHypercube):  # the ends of every range, which the sample may miss
        for key, bounds in chosen.bounds.items():
            for bound, value in zip(("min", "max"), bounds, strict=True):
                value = round(value) if key in chosen.integers else value
                _point_config(base_data, {key: value}, chosen, source, f"{bound} of {key}")
    points = tuple(chosen.points())
    configs = tuple(
        _point_config(base_data, point, chosen, source, f"design point {index} ({describe(point)})")
        for index, point in enumerate(points)
    )
    tests = sum(len(config.shear.normal_stresses) * config.shear.repeats for config in configs)
    if tests > MAX_CAMPAIGN_TESTS:
        raise ConfigError(source, "design", f"{len(points)} points of {tests} tests in all, more "
                                            f"than {MAX_CAMPAIGN_TESTS}; use fewer points, "
                                            f"normal stresses or repeats")
    # Without its own [executor], the base's, which parse_config checked by the same rules.
    executor = parse_executor(data["executor"], source) if "executor" in data else base.executor
    with reading(source):
        for config in configs:
            check_timeout_fits_workers(config, executor)
    return Campaign(source, base, chosen, points, configs, executor)


def _base(data: dict, source: str, directory: Path) -> Config:
    """The base config; a mistake in an inline [base] is named by its base.* key."""
    value = data.get("base")
    if isinstance(value, str):
        path = directory / value
        try:
            return load_config(path)
        except ConfigError as err:
            if err.key != "(file)":
                raise
            raise ConfigError(source, "base", f"{path}: {err.message}; base is a path relative "
                                              f"to the campaign file") from None
    if isinstance(value, dict):
        try:
            return parse_config(value, source)
        except ConfigError as err:
            raise ConfigError(source, f"base.{err.key}", err.message) from None
    raise ConfigError(source, "base", f'expected base = "config.toml" (relative to this file) '
                                      f"or a [base] table of config sections, got "
                                      f"{found(value) if value is not None else 'nothing'}")


def _numeric_keys(base: Config) -> dict[str, float | int | None]:
    """Every key a design may vary, with its value in the base (None: no single value)."""
    data = base.to_dict()
    keys: dict[str, float | int | None] = {
        f"{section}.{name}": value
        for section in DESIGN_SECTIONS
        for name, value in data[section].items()
        if isinstance(value, int | float) and not isinstance(value, bool)
    }
    material = base.material
    same = material.normal_cohesion == material.shear_cohesion
    keys[COHESION] = material.normal_cohesion if same else None
    return keys


def _point_config(
    base_data: dict, point: Point, chosen: Design, source: str, context: str
) -> Config:
    """The base with the point's values, validated; a mistake names the design key."""
    data = copy.deepcopy(base_data)
    for key, value in point.items():
        section, name = key.split(".")
        targets = ("normal_cohesion", "shear_cohesion") if key == COHESION else (name,)
        for target in targets:
            data[section][target] = value
    try:
        return parse_config(data, source)
    except ConfigError as err:
        key = err.key
        if COHESION in point and key in ("material.normal_cohesion", "material.shear_cohesion"):
            key = COHESION
        where = f'design.{chosen.table}."{key}"' if key in point else err.key
        raise ConfigError(source, where, f"{context} makes an invalid config: {err.message}; "
                                         f"change the design so every point is valid") from None
