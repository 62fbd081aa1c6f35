"""A calibrated micro-parameter: its [calibration.parameters.NAME] table read straight into
the type the calibrator moves, every check of its range in one place (its __post_init__)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from yadecal.schema import Choice, Invalid, Number, key

COHESION_PARAMETERS = frozenset({"normal_cohesion", "shear_cohesion", "cohesion"})
LOG_SCALED = COHESION_PARAMETERS | {"young"}  # parameters whose useful values span decades
SCALES = ("linear", "log")
LOG_FLOOR = 1e-3  # a lower bound of 0 is taken as this fraction of the upper one for the log
LOG_DECADES = 2.0  # a parameter of LOG_SCALED is scaled by its log when its range spans these
AUTO = "auto"


def default_scale(name: str, low: float, high: float) -> str:
    """Log for cohesion and stiffness over two decades or more: a fixed step in u then is a
    fixed factor, so a perturbation of a 1e6 Pa range does not jump 1.5e5 Pa straight to 0."""
    if name not in LOG_SCALED or low < 0 or high <= 0:
        return "linear"
    floor = _log_floor(low, high)
    return "log" if math.log10((high + floor) / (low + floor)) >= LOG_DECADES else "linear"


def _log_floor(low: float, high: float) -> float:
    return 0.0 if low > 0 else LOG_FLOOR * high


@dataclass(frozen=True)
class Parameter:
    """A calibrated micro-parameter; u in [0, 1] is its position in the range on its scale.

    `domain`, the [material] key's own check, is given when it is read from a config; a
    scale of "auto" is resolved by default_scale and remembered (`auto`), so the config
    writes back what it read (a journal's fingerprint has "auto")."""

    name: str
    start: float = key(Number(), doc="the value the calibration starts from, within `min` "
                       "and `max`")
    min: float = key(Number(), doc="lower bound, inside the `[material]` key's own limits")
    max: float = key(Number(), doc="upper bound, above `min` and inside the `[material]` "
                     "key's own limits")
    scale: str = key(Choice((AUTO, *SCALES)), "linear", default_doc='`"auto"`',
                     doc='how the range is searched; `"auto"`: log for cohesion and '
                         'stiffness ranges of two decades or more, else linear')
    domain: Number | None = field(default=None, repr=False, compare=False)
    auto: bool = field(default=False, init=False, repr=False, compare=False)

    def __post_init__(self):
        where = f"calibration.parameters.{self.name}"
        for bound in ("min", "max") if self.domain is not None else ():
            value = getattr(self, bound)
            if not self.domain.contains(value):
                raise Invalid(f"{where}.{bound}", f"{value:g} is outside the domain of "
                              f"{self.name}, expected {self.domain.describe()}")
        if not self.min < self.max:
            raise Invalid(where, f"inverted bounds: expected min < max, got {self.min:g} and "
                          f"{self.max:g}")
        if not self.min <= self.start <= self.max:
            raise Invalid(f"{where}.start", f"expected a number in [{self.min:g}, "
                          f"{self.max:g}], got {self.start:g}")
        if self.scale == AUTO:
            object.__setattr__(self, "scale", default_scale(self.name, self.min, self.max))
            object.__setattr__(self, "auto", True)
        if self.scale not in SCALES:
            raise Invalid(f"{where}.scale", f"expected one of {SCALES}, got {self.scale!r}")
        if self.scale == "log" and (self.min < 0 or self.max <= 0):
            raise Invalid(f"{where}.scale", f"a log scale needs min >= 0 and max > 0, not "
                          f"[{self.min:g}, {self.max:g}]; use the linear scale")

    def to_table(self) -> dict:
        """The [calibration.parameters.NAME] table as read ("auto" kept)."""
        return {"start": self.start, "min": self.min, "max": self.max,
                "scale": AUTO if self.auto else self.scale}

    @property
    def _floor(self) -> float:
        return _log_floor(self.min, self.max)

    def to_unit(self, value: float) -> float:
        if self.scale == "linear":
            return (value - self.min) / (self.max - self.min)
        floor = self._floor
        return math.log((value + floor) / (self.min + floor)) / math.log(
            (self.max + floor) / (self.min + floor)
        )

    def from_unit(self, u: float) -> float:
        """The value at u, clipped into the bounds (a float, for JSON and templates)."""
        u = min(max(float(u), 0.0), 1.0)
        if self.scale == "linear":
            value = self.min + u * (self.max - self.min)
        else:
            floor = self._floor
            value = (self.min + floor) * ((self.max + floor) / (self.min + floor)) ** u - floor
        return float(min(max(value, self.min), self.max))

    def per_unit(self, value: float) -> float:
        """d(value)/du at value: turns a Jacobian or an interval from u into units."""
        if self.scale == "linear":
            return self.max - self.min
        floor = self._floor
        return (value + floor) * math.log((self.max + floor) / (self.min + floor))
