"""`yadecal init`'s configs on real YADE: for the shipped lab example and for a lab sheet per
cell kind, the config written at a tiny budget (`--first-look`: below ASTM's proportions, a
few hundred spheres) runs `calibrate --plan` as it stands: its pilot, its noise and its
reach, exit 0. The configs of ASTM's proportions load and render in test_init.py; their
plans take about an hour of 2 cores each, beyond the suite."""

from __future__ import annotations

import json
import math

import pytest

from tests.conftest import ROOT, yadecal
from tests.init_sheets import few_tests_sheet

pytestmark = pytest.mark.yade

EXAMPLE = ROOT / "campaigns/lab_example"


def _plan(tmp_path, *init_args, verdicts=(0,)) -> tuple[str, dict]:
    """init --first-look, then `calibrate --plan` on what it wrote: its printout and reach;
    its exit status one of `verdicts` (6: the target is out of the bounds' reach)."""
    config = tmp_path / "config.toml"
    done = yadecal("init", *init_args, "--first-look", "--output", config, "--cores", "2")
    assert done.returncode == 0, done.stderr
    assert "--first-look: this scene is below ASTM D3080's proportions" in done.stdout
    out = tmp_path / "out"
    plan = yadecal("calibrate", "--plan", config, "--out", out, "--jobs", "2")
    assert plan.returncode in verdicts, plan.stdout + plan.stderr
    assert "expected: about" in plan.stdout
    assert ("unreachable:" in plan.stdout) == (plan.returncode == 6), plan.stdout
    results = [json.loads(path.read_text()) for path in (out / "runs/tests").glob("*/result.json")]
    assert results and all(r["status"] == "ok" and r["n_escaped"] == 0 for r in results)
    return plan.stdout, json.loads((out / "reach.json").read_text())


def test_the_lab_example_s_first_look_plans(tmp_path):
    printed, reach = _plan(tmp_path, "--lab", EXAMPLE / "lab_tests.csv", "--sieve",
                           EXAMPLE / "sieve.csv", "--particles", "320")
    assert "pilot: 16 shear tests" in printed  # 2 lines of the sheet's 4 stresses x 2
    assert [value["name"] for value in reach["values"]][:2] == ["phi", "c"]


@pytest.mark.parametrize(("shape", "particles"), [("circular", 170), ("annular", 900)])
def test_a_sheet_per_cell_kind_gives_a_first_look_that_plans(tmp_path, shape, particles):
    """A cell of 5 largest diameters may not reach the sheet's phi at any friction (its walls
    carry part of it: the circular one gave 27-37 deg from friction 5 to 45): the plan then
    says so, exit 6, which is the first look's answer, not a failure."""
    lab = few_tests_sheet(tmp_path / "lab.csv", 17.0)
    printed, reach = _plan(tmp_path, "--lab", lab, "--cell", shape, "--particles",
                           str(particles), verdicts=(0, 6))
    assert "pilot: 6 shear tests" in printed  # 2 lines of the sheet's 3 stresses
    assert reach["lines"] == 2  # friction at its two bounds, its only parameter
    phi = next(value for value in reach["values"] if value["name"] == "phi")
    assert all(math.isfinite(phi[key]) for key in ("low", "high", "low_se", "high_se"))
