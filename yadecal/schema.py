"""Read TOML tables into typed, checked values, with one-line errors naming file, key and fix.

Every input file of yadecal (a config, a campaign, its design) is read with these pieces: a
check per key (Number, NumberList, Choice, Flag, Text, Texts, Table) that knows what it
expects and says so, `key()` to declare a dataclass field as a TOML key with its check and
default, `read_section` to build such a dataclass from a table (unknown keys refused with the
closest valid name), and `read_toml` for the file itself. Checks raise Invalid, which knows
the dotted key but not the file; the reader of a file turns it into a ConfigError, which
names both (`with reading(source):`).
"""

from __future__ import annotations

import difflib
import math
import os
import re
import sys
import tomllib
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import MISSING, dataclass, field, fields

from yadecal.errors import YadecalError

MAX_DIGITS = 100_000  # longest integer read (to name its key); reading is quadratic in digits


class ConfigError(YadecalError):
    """One mistake in an input file: names the file, the dotted key and what is expected."""

    def __init__(self, source: str, key: str, message: str):
        # All three go to Exception so the error pickles (it may cross process boundaries).
        super().__init__(source, key, message)
        self.source = source
        self.key = key
        self.message = message

    def __str__(self) -> str:
        return printable(f"{self.source}: {self.key}: {self.message}")


class Invalid(ValueError):
    """Raised by checks, which do not know the file; the file's reader adds it. A bad value,
    so a domain type built outside a file (a Parameter in a test) raises a ValueError too."""

    def __init__(self, key: str, message: str):
        super().__init__(key, message)
        self.key = key
        self.message = message


def printable(text: str) -> str:
    """Escape what a terminal would not show as itself (newline, ESC, ...), as repr() does,
    so a key or path from a file can neither split the one-line error nor drive the terminal."""
    if text.isprintable():
        return text
    return "".join(char if char.isprintable() else repr(char)[1:-1] for char in text)


def digits(value: int) -> int:
    """Decimal digits of an integer without str(), which refuses more than 4300 of them."""
    value = abs(value)
    count = max(1, int(value.bit_length() * 0.30102999566398120))  # log10(2)
    return count + 1 if value >= 10**count else count


def show(value: float) -> str:
    """A number for a message: integers exactly, unless too long for one line."""
    if isinstance(value, int):
        return str(value) if digits(value) <= 20 else f"an integer of {digits(value)} digits"
    return f"{value:g}"


def found(value: object) -> str:
    """Describe a TOML value the way the user wrote it, short enough for one line."""
    if isinstance(value, bool):
        return f"boolean {str(value).lower()}"
    kind = {str: "string", int: "integer", float: "float", list: "array", dict: "table"}
    if isinstance(value, int) and digits(value) > 20:
        return show(value)
    try:
        text = repr(value)
    except (ValueError, RecursionError):  # an integer over 4300 digits, or nested too deeply
        text = "..."
    if len(text) > 40:
        text = text[:37] + "..."
    return f"{kind.get(type(value), type(value).__name__)} {text}"


def did_you_mean(word: object, options) -> str:
    """"; did you mean 'X'?" for the closest option, or "" when none is close."""
    close = difflib.get_close_matches(word, list(options), n=1) if isinstance(word, str) else []
    return f"; did you mean '{close[0]}'?" if close else ""


def suggest(word: object, options) -> str:
    """Point at the closest valid name, or list them all when none is close."""
    return did_you_mean(word, options) or "; expected one of: " + ", ".join(options)


def refuse_unknown(table: dict, key: str, allowed, what: str = "unknown key") -> None:
    """Raise Invalid on the first name of `table` not in `allowed`, suggesting the closest."""
    for name in table:
        if name not in allowed:
            where = f"{key}.{name}" if key else name
            raise Invalid(where, f"{what}{suggest(name, allowed)}")


def is_number(value: object) -> bool:
    """A finite int or float, never a bool (TOML's true is no number)."""
    if not isinstance(value, int | float) or isinstance(value, bool):
        return False
    try:
        return math.isfinite(value)
    except OverflowError:  # an integer beyond any float
        return False


@dataclass(frozen=True)
class Number:
    """A finite int or float (never a bool) in an interval; hi requires lo."""

    lo: float | None = None
    hi: float | None = None
    lo_open: bool = False
    hi_open: bool = False
    integer: bool = False

    def describe(self) -> str:
        noun = "an integer" if self.integer else "a number"
        if self.lo is None:
            return noun
        if self.hi is None:
            return f"{noun} {'>' if self.lo_open else '>='} {show(self.lo)}"
        left = "(" if self.lo_open else "["
        right = ")" if self.hi_open else "]"
        return f"{noun} in {left}{show(self.lo)}, {show(self.hi)}{right}"

    def contains(self, value: float) -> bool:
        above = self.lo is None or (value > self.lo if self.lo_open else value >= self.lo)
        below = self.hi is None or (value < self.hi if self.hi_open else value <= self.hi)
        return above and below

    def __call__(self, value: object, key: str) -> float | int:
        kinds = int if self.integer else (int, float)
        if isinstance(value, bool) or not isinstance(value, kinds):
            raise Invalid(key, f"expected {self.describe()}, got {found(value)}")
        if isinstance(value, float) and not math.isfinite(value):
            raise Invalid(key, f"expected a finite number, got {found(value)}")
        if not self.contains(value):  # exact for integers of any length, unlike float()
            raise Invalid(key, f"expected {self.describe()}, got {show(value)}")
        if self.integer:
            return value
        try:
            return float(value)
        except OverflowError:  # an integer beyond 1.8e308, in an interval without a top
            raise Invalid(key, f"expected a finite number, got {show(value)}") from None


def distinct(items, key: str) -> None:
    """Raise Invalid on the first value given twice; linear (a list scan per value took
    21 s for 40,000 values)."""
    seen = set()
    for item in items:
        if item in seen:
            raise Invalid(key, f"expected distinct values, got {show(item)} twice")
        seen.add(item)


@dataclass(frozen=True)
class NumberList:
    """A non-empty array of at most `most` distinct numbers, each passing `item`."""

    item: Number
    most: int

    def describe(self) -> str:
        return (f"a non-empty array of at most {self.most} distinct values, "
                f"each {self.item.describe()}")

    def __call__(self, value: object, key: str) -> tuple[float, ...]:
        if not isinstance(value, list) or not value:
            raise Invalid(key, f"expected {self.describe()}, got {found(value)}")
        if len(value) > self.most:
            raise Invalid(key, f"expected {self.describe()}, got {len(value)} values")
        items = []
        for index, element in enumerate(value):
            try:
                items.append(self.item(element, key))
            except Invalid as err:
                raise Invalid(key, f"element {index}: {err.message}") from None
        distinct(items, key)
        return tuple(items)


@dataclass(frozen=True)
class Choice:
    options: tuple[str, ...]

    def describe(self) -> str:
        return "one of " + ", ".join(f"'{option}'" for option in self.options)

    def __call__(self, value: object, key: str) -> str:
        if not isinstance(value, str) or value not in self.options:
            hint = did_you_mean(value, self.options)
            raise Invalid(key, f"expected {self.describe()}, got {found(value)}{hint}")
        return value


class Flag:
    def describe(self) -> str:
        return "true or false"

    def __call__(self, value: object, key: str) -> bool:
        if not isinstance(value, bool):
            raise Invalid(key, f"expected {self.describe()}, got {found(value)}")
        return value


@dataclass(frozen=True)
class Text:
    """A string, matching `pattern` in full if one is given; `expected` says what is wanted."""

    pattern: re.Pattern | None = None
    expected: str = "a string"

    def describe(self) -> str:
        return self.expected

    def __call__(self, value: object, key: str) -> str:
        if not isinstance(value, str) or not (self.pattern is None
                                              or self.pattern.fullmatch(value)):
            raise Invalid(key, f"expected {self.expected}, got {found(value)}")
        return value


class Texts:
    """An array of strings (possibly empty), read as a tuple."""

    def describe(self) -> str:
        return "an array of strings"

    def __call__(self, value: object, key: str) -> tuple[str, ...]:
        if not isinstance(value, list) or not all(isinstance(item, str) for item in value):
            raise Invalid(key, f"expected {self.describe()}, got {found(value)}")
        return tuple(value)


@dataclass(frozen=True)
class Table:
    """A sub-table read into the dataclass `cls` by read_section."""

    cls: type

    def describe(self) -> str:
        return "a table"

    def __call__(self, value: object, key: str):
        return read_section(self.cls, value, key)


def key(check, default=MISSING, *, doc: str | None = None, unit: str | None = None,
        default_doc: str | None = None):
    """Declare a TOML key as a dataclass field: required unless a default is given. `doc`
    (what the key means), `unit` and `default_doc` (a default that is no literal, such as
    another key's value) sit beside the check so a reference built from the fields
    (yadecal.config_doc) cannot drift from the code."""
    metadata = {"check": check, "doc": doc, "unit": unit, "default_doc": default_doc}
    return field(default=default, metadata=metadata)


def group(cls, prefix: str = "", *, doc: str | None = None, required: str | None = None):
    """Declare a field holding the dataclass `cls`, read from the keys of the same table
    named `prefix` + each of its keys: the TOML stays flat while the code gets one type
    (target.residual_phi_deg is the residual LineEstimate's phi_deg). None when none of them
    is given. `doc` says what the group is and `required` when its required keys are, for
    the reference (yadecal.config_doc)."""
    return field(default=None, metadata={"group": cls, "prefix": prefix, "doc": doc,
                                         "required": required})


def group_keys(spec) -> dict[str, object]:
    """A group field's flat key names, each with its field in the group's dataclass."""
    prefix = spec.metadata["prefix"]
    return {prefix + f.name: f for f in fields(spec.metadata["group"]) if "check" in f.metadata}


def flat_keys(cls) -> dict[str, object]:
    """Every TOML key of `cls` with its field, a group's keys in its place."""
    flat: dict[str, object] = {}
    for f in fields(cls):
        if "group" in f.metadata:
            flat |= group_keys(f)
        elif "check" in f.metadata:
            flat[f.name] = f
    return flat


def read_section(cls, table: object, key: str, prefix: str = "", **fixed):
    """Build the dataclass `cls` from a TOML table, checking each key against its field (its
    name in the table `prefix` + the field's); `fixed` gives the fields that are not TOML
    keys (or a default other than the field's)."""
    if not isinstance(table, dict):
        raise Invalid(key, f"expected a table, got {found(table)}")
    refuse_unknown(table, key, [prefix + name for name in flat_keys(cls)])
    values = dict(fixed)
    for spec in fields(cls):
        if "group" in spec.metadata:
            inner = {name: table[name] for name in group_keys(spec) if name in table}
            if inner:
                values[spec.name] = read_section(spec.metadata["group"], inner, key,
                                                 spec.metadata["prefix"])
            continue
        if "check" not in spec.metadata:
            continue
        check, name = spec.metadata["check"], prefix + spec.name
        if name in table:
            values[spec.name] = check(table[name], f"{key}.{name}")
        elif spec.default is MISSING and spec.name not in fixed:
            raise Invalid(f"{key}.{name}", f"missing required key; expected {check.describe()}")
    return cls(**values)


@contextmanager
def reading(source: str) -> Iterator[None]:
    """Turn the Invalid of a check into the ConfigError of the file `source`."""
    try:
        yield
    except Invalid as err:
        raise ConfigError(source, err.key, err.message) from None


def read_toml(path: str | os.PathLike) -> dict:
    """Parse a TOML file; file-level problems are reported on key "(file)"."""
    source = str(path)
    try:
        with open(path, "rb") as file:
            return _parse_toml(file.read().decode())
    except OSError as err:
        raise ConfigError(source, "(file)", f"cannot read: {err.strerror or err}") from None
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as err:
        raise ConfigError(source, "(file)", f"invalid TOML: {err}") from None
    except ValueError:  # bare, from int(): even the raised limit was exceeded
        raise ConfigError(
            source, "(file)", f"invalid TOML: an integer of more than {MAX_DIGITS} digits"
        ) from None
    except RecursionError:
        raise ConfigError(
            source, "(file)", "invalid TOML: arrays or inline tables nested too deeply"
        ) from None


def _parse_toml(text: str) -> dict:
    """tomllib, reading integers past Python's 4300-digit limit (up to MAX_DIGITS) so that
    the checks can name the key of one; the process-wide limit is restored at once."""
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError:
        raise
    except ValueError:  # tomllib wraps all its own errors: this is int()'s digit limit
        pass
    previous = sys.get_int_max_str_digits()
    sys.set_int_max_str_digits(MAX_DIGITS)
    try:
        return tomllib.loads(text)
    finally:
        sys.set_int_max_str_digits(previous)
