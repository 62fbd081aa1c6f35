"""Designs of experiments: which parameter values a campaign runs, as plain dicts.

A design is parsed from a campaign's `[design]` table and expands to a list of points, each
a dict from dotted config key ("material.friction_deg") to value. Expansion is pure and
deterministic (the LHS has a seed), so the same file always gives the same points, the same
run-store keys, and a resumed campaign finds its finished tests.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import ClassVar

import numpy as np
from scipy.stats import qmc

from yadecal.config import MAX_SEED, MAX_TESTS, ConfigError, _did_you_mean, _found, _suggest

Point = dict[str, float]


@dataclass(frozen=True)
class Grid:
    """Every combination of the listed values; the last parameter varies fastest."""

    kind: ClassVar[str] = "grid"
    table: ClassVar[str] = "values"  # [design.values]: the TOML table of the parameters
    keys: ClassVar[tuple[str, ...]] = ("kind", "values")

    values: dict[str, tuple[float, ...]]

    @property
    def parameters(self) -> tuple[str, ...]:
        return tuple(self.values)

    def points(self) -> list[Point]:
        return [dict(zip(self.values, combo, strict=True))
                for combo in itertools.product(*self.values.values())]


@dataclass(frozen=True)
class LatinHypercube:
    """`n` points, one in each of n equal strata of every parameter's [min, max].

    Parameters whose config value is an integer are rounded, which keeps them in their
    bounds but may put two points in one stratum.
    """

    kind: ClassVar[str] = "lhs"
    table: ClassVar[str] = "bounds"
    keys: ClassVar[tuple[str, ...]] = ("kind", "n", "seed", "bounds")

    bounds: dict[str, tuple[float, float]]
    n: int
    seed: int
    integers: frozenset[str] = frozenset()

    @property
    def parameters(self) -> tuple[str, ...]:
        return tuple(self.bounds)

    def points(self) -> list[Point]:
        # A Generator, not an int: scipy reads an int seed through the legacy RandomState.
        sampler = qmc.LatinHypercube(d=len(self.bounds), seed=np.random.default_rng(self.seed))
        lows, highs = zip(*self.bounds.values(), strict=True)
        unit = sampler.random(self.n)
        scaled = np.asarray(lows) + unit * (np.asarray(highs) - np.asarray(lows))
        return [
            {key: int(round(value)) if key in self.integers else float(value)
             for key, value in zip(self.bounds, row, strict=True)}
            for row in scaled
        ]


@dataclass(frozen=True)
class OneAtATime:
    """The base point, then each parameter through its levels with the others at the base.

    A level equal to the base value is the base point again and is not repeated.
    """

    kind: ClassVar[str] = "one_at_a_time"
    table: ClassVar[str] = "levels"
    keys: ClassVar[tuple[str, ...]] = ("kind", "levels")

    levels: dict[str, tuple[float, ...]]
    base: dict[str, float]

    @property
    def parameters(self) -> tuple[str, ...]:
        return tuple(self.levels)

    def points(self) -> list[Point]:
        points = [dict(self.base)]
        for key, levels in self.levels.items():
            points += [self.base | {key: level} for level in levels if level != self.base[key]]
        return points

    def moved(self, point: Point) -> str | None:
        """The parameter a point moves away from the base (None for the base point)."""
        return next((key for key in self.levels if point[key] != self.base[key]), None)


Design = Grid | LatinHypercube | OneAtATime
KINDS = {cls.kind: cls for cls in (Grid, LatinHypercube, OneAtATime)}


def _is_number(value: object) -> bool:
    if not isinstance(value, int | float) or isinstance(value, bool):
        return False
    try:
        return math.isfinite(value)
    except OverflowError:  # an integer beyond any float
        return False


class _Reader:
    """Checks one [design] table, reporting every mistake with the file and the TOML key."""

    def __init__(self, source: str, numeric: Mapping[str, float | int | None]):
        self.source = source
        self.numeric = numeric

    def error(self, key: str, message: str) -> ConfigError:
        return ConfigError(self.source, key, message)

    def parameters(self, table: object, key: str) -> dict[str, object]:
        if not isinstance(table, dict) or not table:
            raise self.error(key, f'expected a table of "section.key" = ..., got {_found(table)}')
        for name, value in table.items():
            if isinstance(value, dict):
                inner = next(iter(value), "key")
                raise self.error(f"{key}.{name}", f'a dotted config key must be quoted: write '
                                                  f'"{name}.{inner}" = ...')
            if name not in self.numeric:
                raise self.error(f'{key}."{name}"', "not a single-number config key a design "
                                 "can vary" + _suggest(name, self.numeric))
        if "material.cohesion" in table:
            clash = sorted(set(table) & {"material.normal_cohesion", "material.shear_cohesion"})
            if clash:
                raise self.error(f'{key}."material.cohesion"',
                                 f"sets both cohesions, so it cannot be varied alongside "
                                 f"'{clash[0]}'; keep one of them")
        return table

    def values(self, table: object, key: str) -> dict[str, tuple[float, ...]]:
        out = {}
        for name, values in self.parameters(table, key).items():
            where = f'{key}."{name}"'
            if not isinstance(values, list) or not values:
                raise self.error(where, f"expected a non-empty array of numbers, got "
                                        f"{_found(values)}")
            seen = set()  # linear, as config's distinct normal stresses
            for index, value in enumerate(values):
                if not _is_number(value):
                    raise self.error(where, f"element {index}: expected a finite number, got "
                                            f"{_found(value)}")
                if value in seen:
                    raise self.error(where, f"expected distinct values, got {value:g} twice")
                seen.add(value)
            out[name] = tuple(values)
        return out

    def bounds(self, table: object, key: str) -> dict[str, tuple[float, float]]:
        out = {}
        for name, pair in self.parameters(table, key).items():
            where = f'{key}."{name}"'
            if not (isinstance(pair, list) and len(pair) == 2 and all(map(_is_number, pair))):
                raise self.error(where, f"expected [min, max] with two finite numbers, got "
                                        f"{_found(pair)}")
            if not pair[0] < pair[1]:
                raise self.error(where, f"inverted bounds: expected min < max, got "
                                        f"{pair[0]:g} and {pair[1]:g}")
            out[name] = (float(pair[0]), float(pair[1]))
        return out

    def integer(self, table: dict, name: str, lowest: int, highest: int,
                default: int | None) -> int:
        value = table.get(name, default)
        expected = f"an integer >= {lowest} and <= {highest}"
        if value is None:
            raise self.error(f"design.{name}", f"missing required key; expected {expected}")
        if (isinstance(value, bool) or not isinstance(value, int)
                or not lowest <= value <= highest):
            raise self.error(f"design.{name}", f"expected {expected}, got {_found(value)}")
        return value


def parse_design(table: object, source: str, numeric: Mapping[str, float | int | None]) -> Design:
    """Validate a `[design]` table; `numeric` maps every variable key to its base value.

    Only the design's own shape is checked here; whether each point makes a valid config
    is for the caller, which knows how to build one.
    """
    reader = _Reader(source, numeric)
    if not isinstance(table, dict):
        raise reader.error("design", f"expected a table, got {_found(table)}")
    kind = table.get("kind")
    expected = ", ".join(f"'{name}'" for name in KINDS)
    if kind is None:
        raise reader.error("design.kind", f"missing required key; expected one of {expected}")
    if not isinstance(kind, str) or kind not in KINDS:
        raise reader.error("design.kind", f"expected one of {expected}, got {_found(kind)}"
                                          f"{_did_you_mean(kind, KINDS)}")
    cls = KINDS[kind]
    for name in table:
        if name not in cls.keys:
            raise reader.error(f"design.{name}", f"unknown key for kind '{kind}'"
                                                 + _suggest(name, cls.keys))
    key = f"design.{cls.table}"
    if cls.table not in table:
        raise reader.error(key, f"missing required table [{key}] for kind '{kind}'")
    if cls is Grid:
        values = reader.values(table[cls.table], key)
        if (n := math.prod(map(len, values.values()))) > MAX_TESTS:  # each a failure line
            raise reader.error(key, f"{n} grid points, more than {MAX_TESTS}; use fewer values")
        return Grid(values)
    if cls is LatinHypercube:
        bounds = reader.bounds(table[cls.table], key)
        integers = frozenset(name for name in bounds if isinstance(numeric[name], int))
        return LatinHypercube(bounds, reader.integer(table, "n", 1, MAX_TESTS, None),
                              reader.integer(table, "seed", 0, MAX_SEED, 0), integers)
    levels = reader.values(table[cls.table], key)
    for name in levels:
        if numeric[name] is None:
            raise reader.error(f'{key}."{name}"', "the base has no single value of it to return "
                               "to (its normal_cohesion and shear_cohesion differ); make them "
                               "equal in the base or vary them separately")
    return OneAtATime(levels, {name: numeric[name] for name in levels})
