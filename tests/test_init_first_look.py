"""`yadecal init --first-look`: a budget below ASTM D3080's proportions gives the largest cell
of their shape it fills, down to the least the config accepts, and the file says so; a
budget that fills ASTM's cell is not changed by it. No YADE (test_init_yade.py runs them)."""

from __future__ import annotations

import pytest
from click.testing import CliRunner

from tests.conftest import ROOT
from tests.init_sheets import line_sheet
from tests.test_init import init, rendered, written
from yadecal.calibration.init.init_config import FIRST_LOOK_NOTE
from yadecal.calibration.init.init_scene import FIRST_LOOK
from yadecal.cli import main
from yadecal.config import ASTM_HEIGHT_PER_DIAMETER, ASTM_SIDES_PER_DIAMETER, astm_warning

SIEVE = ROOT / "campaigns/lab_example/sieve.csv"
# budgets between the first look's least scene and ASTM's smallest cell, for uniform spheres
BUDGETS = {"rectangular": 600, "circular": 400, "annular": 1500}


@pytest.mark.parametrize("shape", list(BUDGETS))
def test_a_first_look_is_the_largest_cell_of_astm_shape_the_budget_fills(tmp_path, shape):
    lab = line_sheet(tmp_path / "lab.csv", 25.0, 3000.0)
    budget = BUDGETS[shape]
    out, printed = init(tmp_path, lab, "--cell", shape, "--particles", budget, "--first-look")
    config, _ = written(out)
    rendered(config)
    box, largest = config.box, config.particles.largest_diameter()
    across, high = box.narrowest() / largest, box.height / largest
    assert FIRST_LOOK.across <= across < ASTM_SIDES_PER_DIAMETER
    assert FIRST_LOOK.high <= high < ASTM_HEIGHT_PER_DIAMETER
    # ASTM's shape: both sizes the same share of the way from the first look's to ASTM's
    shares = ((across - FIRST_LOOK.across) / (ASTM_SIDES_PER_DIAMETER - FIRST_LOOK.across),
              (high - FIRST_LOOK.high) / (ASTM_HEIGHT_PER_DIAMETER - FIRST_LOOK.high))
    assert abs(shares[0] - shares[1]) < 0.1, shares
    # the largest such cell: it takes most of the budget (the 0.1 mm grid moves the count)
    assert 0.75 * budget <= config.particles.count <= budget
    text = out.read_text()
    assert FIRST_LOOK_NOTE.split(":")[0] in printed and "--first-look" in text
    warning = astm_warning(config)
    assert warning is not None and "first look" in warning
    assert "--first-look: the largest cell of ASTM D3080's shape" in text.replace("\n# ", " ")


def test_a_budget_that_fills_astm_s_cell_is_not_changed_by_it(tmp_path):
    lab = line_sheet(tmp_path / "lab.csv", 25.0, 3000.0)
    plain, _ = init(tmp_path, lab, "--particles", "8000", name="plain.toml")
    looked, _ = init(tmp_path, lab, "--particles", "8000", "--first-look", name="look.toml")
    assert looked.read_text() == plain.read_text()
    assert astm_warning(written(looked)[0]) is None


def test_in_the_lab_cell_it_coarse_grains_past_astm_down_to_the_least(tmp_path):
    lab = line_sheet(tmp_path / "lab.csv", 25.0, 3000.0)
    cell = ("--cell", "circular", "--diameter", "0.03", "--height", "0.012")
    out, _ = init(tmp_path, lab, "--sieve", SIEVE, *cell, "--particles", "1000",
                  "--first-look")
    config, _ = written(out)
    box, particles = config.box, config.particles
    assert (box.diameter, box.height) == (0.03, 0.012)  # the lab's cell, as given
    assert particles.count <= 1000 and particles.size_scale > 1
    across = box.narrowest() / particles.largest_diameter()
    high = box.height / particles.largest_diameter()
    assert across >= FIRST_LOOK.across and high >= FIRST_LOOK.high
    assert high < ASTM_HEIGHT_PER_DIAMETER  # below ASTM's: without --first-look, refused
    refused = CliRunner().invoke(main, ["init", "--lab", str(lab), "--sieve", str(SIEVE),
                                        *cell, "--particles", "1000", "--output",
                                        str(tmp_path / "astm.toml")])
    assert refused.exit_code == 2 and "--first-look" in refused.output


def test_below_astm_the_refusal_names_first_look(tmp_path):
    lab = line_sheet(tmp_path / "lab.csv", 25.0, 3000.0)
    done = CliRunner().invoke(main, ["init", "--lab", str(lab), "--particles", "600",
                                     "--output", str(tmp_path / "c.toml")])
    assert done.exit_code == 2 and "give --first-look" in done.output
    assert not (tmp_path / "c.toml").exists()
