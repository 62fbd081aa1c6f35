"""A calibration against a Jenike yield locus with real YADE: simulate the locus of a known
bond cohesion on the quickstart scene, then find the cohesion back from its phi_lin, c and
sigma_c.

Every cohesion continues the same pre-shear of the seed (bonds form after it), so after the
truth's line each calibration line costs its four shears to failure only.  ffc is not the
target here: on this 440-sphere scene the pre-shear's shear stress varies by 12.9% between
seeds (10 seeds: 16.7 +/- 2.2 kPa at 50 kPa), so one seed's ffc is too noisy a target for a
test of minutes; tests/test_locus_target.py checks ffc on a test double.
"""

from __future__ import annotations

import json

import pytest

from tests.output_keys import assert_documented
from tests.test_calibrate_yade import calibrate_to_truth, cohesion_problem
from tests.test_jenike_yade import SHEAR
from yadecal.line.jenike import evaluate_records
from yadecal.line.yield_locus import REPORTED

pytestmark = pytest.mark.yade
SIGMA_C_TOLERANCE = 0.2  # of the truth's sigma_c (c's tolerance is 23% of its c)


def sigma_c_target(truth) -> dict:
    sigma_c = evaluate_records(truth.line.records).values()["sigma_c_pa"]
    return {"sigma_c_pa": sigma_c, "sigma_c_tol_pa": SIGMA_C_TOLERANCE * sigma_c}


def test_calibration_reaches_a_simulated_yield_locus(tmp_path):
    data = cohesion_problem()
    data["shear"] |= SHEAR | {"preshear_normal_stress": 50e3, "repeats": 1,
                              "normal_stresses": [10e3, 20e3, 30e3, 40e3]}
    out = tmp_path / "out"
    # the truth's line goes into the calibration's own store: it continues that pre-shear
    report, done, _ = calibrate_to_truth(tmp_path, data, out / "runs", sigma_c_target)
    sigma_c = next(m for m in report["macros"] if m["name"] == "sigma_c")
    assert abs(sigma_c["value"] - sigma_c["target"]) <= sigma_c["tolerance"]
    assert sigma_c["se"] <= sigma_c["tolerance"] / 2
    assert "sigma_c_pa" in report["jacobian_rows"] and "sigma_c = " in done.stdout
    # one pre-shear per seed whatever the cohesion (and one more per test retried at a
    # smaller timestep): the tests outnumber them
    results = [json.loads(r.read_text()) for r in (out / "runs" / "tests").glob("*/result.json")]
    seeds = {result["seed"] for result in results}
    retried = sum(len(result["attempts"]) > 1 for result in results)
    presheared = list((out / "runs" / "presheared").iterdir())
    assert len(presheared) <= len(seeds) + retried < report["n_simulations"] / 2
    locus = json.loads((out / "final" / "yield_locus.json").read_text())
    assert_documented(locus, "yield_locus.json")
    assert all(locus[key] is not None for key in REPORTED)
    assert locus["phi_lin_deg"] == pytest.approx(report["final_failure_line"]["phi_deg"])
