"""The sieve table's arithmetic, its checks and the realised percentiles (no YADE)."""

from __future__ import annotations

import inspect
import math

import numpy as np
import pytest

from tests.conftest import tiny_config
from yadecal.psd import SieveTable, TableError, check_table, mass_percentiles, read_sieve_csv
from yadecal.sim.scripts import render_shear_script

TABLE = SieveTable((1e-3, 2e-3, 4e-3), (0.0, 0.5, 1.0))


def test_table_percentiles_interpolate_linearly_in_size_between_sieves():
    assert TABLE.size_at(0.5) == pytest.approx(2e-3)
    assert TABLE.size_at(0.25) == pytest.approx(1.5e-3)
    assert TABLE.size_at(0.75) == pytest.approx(3e-3)
    assert TABLE.size_at(0.0) == 1e-3 and TABLE.size_at(1.0) == 4e-3


def test_rows_without_mass_do_not_widen_the_sizes():
    table = SieveTable((0.5e-3, 1e-3, 2e-3, 4e-3, 8e-3), (0.0, 0.0, 0.5, 1.0, 1.0))
    assert (table.smallest_m, table.largest_m, table.largest_row) == (1e-3, 4e-3, 3)
    assert table.size_at(0.5) == pytest.approx(2e-3)
    assert table.mean_volume_m3() == pytest.approx(TABLE.mean_volume_m3())


def test_scaling_multiplies_every_size_and_the_volume_by_its_cube():
    scaled = TABLE.scaled(2.5)
    assert scaled.sizes_m == pytest.approx((2.5e-3, 5e-3, 10e-3))
    assert scaled.size_at(0.5) == pytest.approx(2.5 * TABLE.size_at(0.5))
    assert scaled.mean_volume_m3() == pytest.approx(2.5**3 * TABLE.mean_volume_m3())


def test_mean_volume_is_the_solid_volume_per_particle_of_the_table():
    """Numerically: mass spread evenly over each interval's sizes, counted as d^3 spheres."""
    count = 0.0
    for row in (1, 2):
        a, b = TABLE.sizes_m[row - 1], TABLE.sizes_m[row]
        d = np.linspace(a, b, 200_001)
        mass_per_size = (TABLE.passing[row] - TABLE.passing[row - 1]) / (b - a)
        count += np.trapezoid(mass_per_size / (math.pi / 6 * d**3), d)
    assert TABLE.mean_volume_m3() == pytest.approx(1.0 / count, rel=1e-6)
    narrow = SieveTable((1e-3, 1.0001e-3), (0.0, 1.0))
    assert narrow.mean_volume_m3() == pytest.approx(math.pi / 6 * 1e-9, rel=1e-3)


def test_mass_percentiles_of_two_spheres_by_hand():
    # masses 1 and 8: 1/9 of the mass passes at d = 1, all of it at d = 2
    d10, d50, d100 = mass_percentiles([2.0, 1.0], [0.1, 0.5, 1.0])
    assert d10 == 1.0
    assert d50 == pytest.approx(1.0 + (0.5 - 1 / 9) / (8 / 9))
    assert d100 == 2.0
    assert mass_percentiles([3.0] * 5, [0.1, 0.5, 0.9]) == [3.0, 3.0, 3.0]


def test_mass_percentiles_of_a_sample_drawn_from_the_table_match_the_table():
    """Spheres drawn by number from the table (mass uniform in size per interval, so the
    number ~ 1/d^3): their percentiles by mass are the table's."""
    rng = np.random.default_rng(7)
    weights = [0.5 * (a**-2 - b**-2) / (b - a) for a, b in ((1e-3, 2e-3), (2e-3, 4e-3))]
    rows = rng.choice(2, size=200_000, p=np.array(weights) / sum(weights))
    u = rng.random(rows.size)
    a = np.where(rows == 0, 1e-3, 2e-3)
    b = 2 * a
    d = 1.0 / np.sqrt(a**-2 - u * (a**-2 - b**-2))  # inverse of the 1/d^3 distribution
    for fraction, found in zip((0.1, 0.5, 0.9), mass_percentiles(d, [0.1, 0.5, 0.9]),
                               strict=True):
        assert found == pytest.approx(TABLE.size_at(fraction), rel=0.01)


@pytest.mark.parametrize(("sizes", "passing", "row", "column", "words"), [
    ((1e-3, 2e-3, 3e-3), (0.0, 0.6, 0.5), 2, "passing", "cannot fall"),
    ((1e-3, 2e-3, 3e-3), (0.0, 1.0), 2, "passing", "2 passing fractions for 3 sizes"),
    ((1e-3,), (1.0,), 0, "size", "at least 2 rows"),
    ((1e-3, 1e-3, 3e-3), (0.0, 0.5, 1.0), 1, "size", "sizes must increase"),
    ((1e-3, 2e-3), (0.2, 1.0), 0, "passing", "must be 0"),
    ((1e-3, 2e-3), (0.0, 1.5), 1, "passing", "in [0, 1]"),
    ((1e-3, 2e-3), (0.0, 0.9), 1, "passing", "last fraction must be 1"),
    ((-1e-3, 2e-3), (0.0, 1.0), 0, "size", "positive"),
])
def test_a_table_is_refused_at_its_first_wrong_row(sizes, passing, row, column, words):
    with pytest.raises(TableError) as caught:
        check_table(sizes, passing)
    assert (caught.value.row, caught.value.column) == (row, column)
    assert words in caught.value.message


def test_csv_columns_and_rows():
    sizes, passing = read_sieve_csv("size_m, passing\n0.001,0\n\n0.002,1\n")
    assert (sizes, passing) == ((0.001, 0.002), (0.0, 1.0))
    with pytest.raises(TableError) as caught:
        read_sieve_csv("passing,size_m\n0,0.001\n")
    assert caught.value.row == -1 and "size_m,passing" in caught.value.message
    with pytest.raises(TableError) as caught:
        read_sieve_csv("size_m,passing\n0.001,0\n0.002\n")
    assert caught.value.row == 1 and "2 values" in caught.value.message


def test_the_script_holds_mass_percentiles_verbatim():
    script = render_shear_script(tiny_config(), 20e3, 1)
    assert inspect.getsource(mass_percentiles) in script
