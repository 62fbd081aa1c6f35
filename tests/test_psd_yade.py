"""A sieve table in real YADE: the poured packing follows it by mass, at size_scale."""

from __future__ import annotations

import json

import pytest

from tests.conftest import tiny_data, yadecal_ok
from yadecal.psd import SieveTable
from yadecal.testing.config_files import write_toml

SIZE_SCALE = 1.2
TABLE = SieveTable((0.0010, 0.0013, 0.0017, 0.0020), (0.0, 0.3, 0.7, 1.0))  # times 1.2: the box


@pytest.mark.yade
def test_the_packing_follows_the_sieve_table_by_mass_at_size_scale(tmp_path):
    data = tiny_data()
    for key in ("radius", "radius_rel_fuzz"):
        del data["particles"][key]
    data["particles"] |= {"count": 600, "psd_sizes_m": list(TABLE.sizes_m),
                          "psd_passing": list(TABLE.passing), "size_scale": SIZE_SCALE}
    data["shear"] |= {"displacement": 0.001, "log_points": 20}
    config = write_toml(tmp_path / "psd.toml", data)
    out = tmp_path / "out"
    yadecal_ok("shear", config, "--normal-stress", "1e4", "--out", out)
    result = json.loads((out / "result.json").read_text())
    psd = result["psd"]
    scaled = TABLE.scaled(SIZE_SCALE)
    assert psd["count"] == result["n_particles"] == 600
    assert psd["d50_m"] == pytest.approx(scaled.size_at(0.5), rel=0.05)
    assert psd["d_max_m"] <= scaled.largest_m
    assert psd["d10_m"] < psd["d50_m"] < psd["d90_m"] <= psd["d_max_m"]
    assert result["particles.size_scale"] == SIZE_SCALE
    assert (out / "psd.png").stat().st_size > 0
