"""Particle size distributions: a lab's sieve table and the percentiles of a packing.

A sieve table gives, for increasing sieve sizes (particle diameters), the cumulative mass
fraction passing each. Between two sieves the mass passing is taken as linear in size, as
YADE's makeCloud takes it with distributeMass=True, so the percentiles, the number of
particles per unit of solid volume and the packing that makeCloud generates all read the
same table the same way. The realised distribution of a packing is the same curve built
from its spheres (mass ~ d^3): `mass_percentiles`, which the script holds verbatim.
"""

from __future__ import annotations

import csv
import io
import math
from bisect import bisect_left
from dataclasses import dataclass

SIZE_COLUMN, PASSING_COLUMN = "size_m", "passing"
REPORTED_FRACTIONS = {"d10_m": 0.1, "d50_m": 0.5, "d90_m": 0.9}
CURVE_POINTS = 41  # points of the realised curve kept for psd.png


class TableError(Exception):
    """A row of a sieve table is wrong: `row` (0-based) of `column` ("size" or "passing")."""

    def __init__(self, row: int, column: str, message: str):
        super().__init__(row, column, message)
        self.row = row
        self.column = column
        self.message = message


@dataclass(frozen=True)
class SieveTable:
    """Sieve sizes (diameters, m, increasing) and the cumulative mass fraction passing each,
    from 0 at the first to 1 at the last."""

    sizes_m: tuple[float, ...]
    passing: tuple[float, ...]

    def __post_init__(self):
        check_table(self.sizes_m, self.passing)

    def scaled(self, factor: float) -> SieveTable:
        """Every size times `factor` (coarse graining); the fractions unchanged."""
        return SieveTable(tuple(size * factor for size in self.sizes_m), self.passing)

    @property
    def largest_row(self) -> int:
        """The first row at which everything passes: no particle is larger than its size."""
        return next(i for i, p in enumerate(self.passing) if p >= 1.0)

    @property
    def largest_m(self) -> float:
        return self.sizes_m[self.largest_row]

    @property
    def smallest_m(self) -> float:
        """The last size at which nothing passes: no particle is smaller."""
        return self.sizes_m[max(i for i, p in enumerate(self.passing) if p <= 0.0)]

    def size_at(self, fraction: float) -> float:
        """The diameter below which `fraction` of the mass lies (d50: fraction 0.5)."""
        if not 0.0 <= fraction <= 1.0:
            raise ValueError(f"a mass fraction is in [0, 1], got {fraction}")
        if fraction <= 0.0:
            return self.smallest_m
        row = bisect_left(self.passing, fraction)
        below, above = self.passing[row - 1], self.passing[row]
        lo, hi = self.sizes_m[row - 1], self.sizes_m[row]
        return lo + (fraction - below) / (above - below) * (hi - lo)

    def particles_per_volume(self) -> float:
        """Particles per m3 of solid: in each interval [a, b] holding mass fraction w, linear
        in size, the number is w / (b - a) * integral of 6 / (pi D^3) dD from a to b."""
        total = 0.0
        for row in range(1, len(self.sizes_m)):
            a, b = self.sizes_m[row - 1], self.sizes_m[row]
            w = self.passing[row] - self.passing[row - 1]
            total += w / (b - a) * 3.0 / math.pi * (a**-2 - b**-2)
        return total

    def mean_volume_m3(self) -> float:
        """The mean volume of a particle, by number: solid volume over particle count."""
        return 1.0 / self.particles_per_volume()


def check_table(sizes: tuple[float, ...], passing: tuple[float, ...]) -> None:
    """Raise TableError at the first row that makes the table no size distribution."""
    if len(passing) != len(sizes):
        raise TableError(min(len(sizes), len(passing)), "passing",
                         f"{len(passing)} passing fractions for {len(sizes)} sizes: give one "
                         "fraction per size")
    if len(sizes) < 2:
        raise TableError(0, "size", f"a sieve table needs at least 2 rows, got {len(sizes)}")
    for row, (size, fraction) in enumerate(zip(sizes, passing, strict=True)):
        if not (math.isfinite(size) and size > 0.0):
            raise TableError(row, "size", f"a sieve size is a positive number of m, got {size:g}")
        if not (math.isfinite(fraction) and 0.0 <= fraction <= 1.0):
            raise TableError(row, "passing",
                             f"a passing fraction is in [0, 1], got {fraction:g}")
        if row and size <= sizes[row - 1]:
            raise TableError(row, "size", f"sizes must increase: {size:g} m after "
                             f"{sizes[row - 1]:g} m")
        if row and fraction < passing[row - 1]:
            raise TableError(row, "passing", f"the cumulative fraction passing cannot fall: "
                             f"{fraction:g} after {passing[row - 1]:g}")
    if passing[0] != 0.0:
        raise TableError(0, "passing", f"the packing has no particle below the first size, so "
                         f"its passing must be 0, got {passing[0]:g}; add a smaller size with "
                         "passing 0 for the fines")
    if passing[-1] != 1.0:
        raise TableError(len(passing) - 1, "passing",
                         f"everything passes the largest sieve: the last fraction must be 1, "
                         f"got {passing[-1]:g}")


def read_sieve_csv(text: str) -> tuple[tuple[float, ...], tuple[float, ...]]:
    """The columns size_m,passing of a sieve table's CSV; TableError names the data row
    (0-based, the header not counted) of a value that is not a number; row -1 is the
    header."""
    rows = [row for row in csv.reader(io.StringIO(text)) if any(cell.strip() for cell in row)]
    header = [cell.strip() for cell in rows[0]] if rows else []
    if header != [SIZE_COLUMN, PASSING_COLUMN]:
        raise TableError(-1, "header", f"expected the columns {SIZE_COLUMN},{PASSING_COLUMN}, "
                         f"got {','.join(header) or 'nothing'}")
    sizes, passing = [], []
    for row, cells in enumerate(rows[1:]):
        if len(cells) != 2:
            raise TableError(row, "size", f"expected 2 values (size_m,passing), got {len(cells)}")
        try:
            size, fraction = (float(cell) for cell in cells)
        except ValueError:
            raise TableError(row, "size", f"expected two numbers, got {','.join(cells)}") from None
        sizes.append(size)
        passing.append(fraction)
    return tuple(sizes), tuple(passing)


# The script holds this function verbatim (a test checks it): one source for the percentiles.
def mass_percentiles(diameters, fractions):
    """The diameter below which each of `fractions` (increasing) of the mass lies: the
    spheres sorted by size, each adds d^3 to the mass passing, linear between two spheres."""
    ordered = sorted(diameters)
    total = sum(d ** 3 for d in ordered)
    passing = []
    running = 0.0
    for d in ordered:
        running += d ** 3
        passing.append(running / total)
    found = []
    row = 0
    for fraction in fractions:
        while row < len(ordered) - 1 and passing[row] < fraction:
            row += 1
        if row == 0:
            found.append(ordered[0])
        else:
            below, above = passing[row - 1], passing[row]
            share = min(1.0, (fraction - below) / (above - below))
            found.append(ordered[row - 1] + share * (ordered[row] - ordered[row - 1]))
    return found
