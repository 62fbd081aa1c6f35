"""Lab tests and a lab's Jenike sheet as the target (issue 29): fitted by the code that fits a
simulated line or locus, with the lab's standard errors and covariance passed on, tolerances
derived where left out, and target.json written by `calibrate --plan`. No YADE: the plan runs
on test_calibrate's TEST DOUBLE of the evaluator.
"""

from __future__ import annotations

import importlib
import json
import math
import tomllib

import numpy as np
import pandas as pd
import pytest
from click.testing import CliRunner
from scipy import stats

from tests.conftest import ROOT, tiny_data
from tests.test_calibrate import (
    calibrate_command,
    cli_doubles,  # noqa: F401 (a fixture of the tests below)
    quickstart_data,
)
from yadecal.calibration.findings.identification import identify
from yadecal.calibration.model.model import fit_local_model
from yadecal.calibration.target.lab_target import (
    PHI_TOL_FLOOR_DEG,
    STRESS_TOL_FLOOR,
    half_width,
    resolve_target,
)
from yadecal.calibration.target.problem import Parameter, problem_of
from yadecal.config import ConfigError, load_config
from yadecal.line.failure_line import MIN_TESTS
from yadecal.line.fitting import fit_table
from yadecal.line.yield_locus import SeedLocus, evaluate_yield_locus, flowability
from yadecal.testing.analytic import AnalyticShearDouble
from yadecal.testing.config_files import write_toml

RNG = np.random.default_rng(29)
SIGMA = np.repeat([10e3, 20e3, 30e3, 40e3], 3)
PEAK = np.tan(np.radians(31.0)) * SIGMA + 1500.0 + RNG.normal(0.0, 400.0, SIGMA.size)
RESIDUAL = np.tan(np.radians(28.0)) * SIGMA + 300.0 + RNG.normal(0.0, 300.0, SIGMA.size)


def lab_config(tmp_path, rows: pd.DataFrame, target: dict | None = None, name="lab.csv",
               **sections) -> str:
    """The tiny scene with [target] lab_tests = the rows' CSV, and [calibration]."""
    rows.to_csv(tmp_path / name, index=False)
    data = tiny_data()
    data["target"] = {"lab_tests": name} | (target or {})
    data["calibration"] = {"parameters": {"friction_deg": {"start": 25, "min": 10, "max": 40}}}
    for section, values in sections.items():
        data.setdefault(section, {}).update(values)
    return str(write_toml(tmp_path / "lab.toml", data))


def lab_rows(residual=True) -> pd.DataFrame:
    rows = pd.DataFrame({"sample": [f"S{i % 3}" for i in range(SIGMA.size)],
                         "normal_stress_pa": SIGMA, "peak_shear_stress_pa": PEAK})
    if residual:
        rows["residual_shear_stress_pa"] = RESIDUAL
    return rows


def simulated_line(tau, strength="peak"):
    """The same numbers as a simulated line's tests table, fitted by the simulations' code."""
    table = pd.DataFrame({"status": "ok", "normal_stress_pa": SIGMA,
                          f"{strength}_shear_stress_pa": tau})
    return fit_table(table, strength, min_tests=MIN_TESTS)


def test_a_lab_line_is_the_target_a_simulated_line_of_the_same_tests_would_give(tmp_path):
    resolved = resolve_target(load_config(lab_config(tmp_path, lab_rows())))
    target = resolved.config.target
    for line, tau, strength in ((target.estimate, PEAK, "peak"),
                                (target.residual, RESIDUAL, "residual")):
        fit = simulated_line(tau, strength)
        assert line.phi_deg == pytest.approx(fit.phi_deg, rel=1e-12)
        assert line.c_pa == pytest.approx(fit.c_pa, rel=1e-12)
        assert line.phi_se_deg == pytest.approx(fit.phi_se_deg, rel=1e-12)
        assert line.c_se_pa == pytest.approx(fit.c_se_pa, rel=1e-12)
        assert resolved.fits[strength].phi_ci_deg == pytest.approx(fit.phi_ci_deg, rel=1e-12)
        cov = line.phi_c_cov_deg_pa
        assert cov == pytest.approx(fit.estimate.phi_c_cov_deg_pa, rel=1e-12)
        assert cov < 0  # stresses all positive: a steeper line crosses the axis lower
    assert target.lab_tests is None and target.residual is not None
    assert resolved.n_tests == SIGMA.size and resolved.n_samples == 3


def test_phi_c_covariance_is_the_delta_method_of_the_slope_s(tmp_path):
    """Cov(phi, c) against the spread of phi and c over many noisy lab lines."""
    rng = np.random.default_rng(7)
    phis, cs, estimates = [], [], []
    for _ in range(4000):
        tau = np.tan(np.radians(31.0)) * SIGMA + 1500.0 + rng.normal(0.0, 400.0, SIGMA.size)
        fit = simulated_line(tau)
        phis.append(fit.phi_deg)
        cs.append(fit.c_pa)
        estimates.append(fit.estimate.phi_c_cov_deg_pa)
    empirical = np.cov(phis, cs)[0, 1]
    assert np.mean(estimates) == pytest.approx(empirical, rel=0.1)
    assert empirical < 0


def test_derived_tolerances_are_half_the_95_interval_with_a_floor_and_given_ones_are_kept(
        tmp_path):
    derived = resolve_target(load_config(lab_config(tmp_path, lab_rows())))
    fit, target = derived.fits["peak"], derived.config.target
    assert target.phi_tol_deg == pytest.approx(max(half_width(fit.phi_ci_deg),
                                                   PHI_TOL_FLOOR_DEG))
    assert target.c_tol_pa == pytest.approx(max(half_width(fit.c_ci_pa),
                                                STRESS_TOL_FLOOR * np.mean(PEAK)))
    assert set(derived.derived) == {"phi_tol_deg", "c_tol_pa", "residual_phi_tol_deg",
                                    "residual_c_tol_pa"}
    given = resolve_target(load_config(lab_config(
        tmp_path, lab_rows(), {"phi_tol_deg": 0.7, "residual_c_tol_pa": 250.0})))
    assert given.config.target.phi_tol_deg == 0.7
    assert given.config.target.residual_c_tol_pa == 250.0
    assert "phi_tol_deg" not in given.derived and "c_tol_pa" in given.derived
    # A lab line on a perfect straight line has no spread: the floors hold the tolerances up.
    exact = lab_rows(residual=False)
    exact["peak_shear_stress_pa"] = 0.6 * SIGMA + 1000.0
    floored = resolve_target(load_config(lab_config(tmp_path, exact))).config.target
    assert floored.phi_tol_deg == PHI_TOL_FLOOR_DEG
    assert floored.c_tol_pa == pytest.approx(STRESS_TOL_FLOOR * np.mean(0.6 * SIGMA + 1000.0))
    assert floored.residual is None


def test_a_residual_strength_target_is_the_residual_column_s_line(tmp_path):
    resolved = resolve_target(load_config(lab_config(tmp_path, lab_rows(),
                                                     {"strength": "residual"})))
    assert resolved.config.target.estimate.phi_deg == pytest.approx(simulated_line(
        RESIDUAL, "residual").phi_deg)
    assert resolved.config.target.residual is None and list(resolved.fits) == ["residual"]


def test_the_lab_s_covariance_reaches_the_parameter_intervals(tmp_path):
    """The problem's target covariance holds the lab line's Cov(phi, c), and identify's
    intervals differ from those of the standard errors alone."""
    resolved = resolve_target(load_config(lab_config(tmp_path, lab_rows(residual=False))))
    target = problem_of(resolved.config).target
    fit = simulated_line(PEAK)
    assert target.covariance[0, 1] == target.covariance[1, 0] == pytest.approx(
        fit.estimate.phi_c_cov_deg_pa)
    assert np.diag(target.covariance) == pytest.approx(target.uncertainty**2)
    # A two-parameter local model on a quiet double: the target's error dominates.
    parameters = (Parameter("friction_deg", 25, 10, 40), Parameter("cohesion", 1e4, 0, 1e5))
    u = np.array([[a, b] for a in (0.3, 0.5, 0.7) for b in (0.3, 0.5, 0.7) for _ in SIGMA[:4]])
    sigma = np.tile(SIGMA[::3], 9)
    # friction and cohesion both move phi and c, so the target's Cov(phi, c) moves each
    # parameter's interval (with a diagonal Jacobian it would tilt them only)
    tau = (np.tan(np.radians(20 + 15 * u[:, 0] + 5 * u[:, 1])) * sigma + 4000 * u[:, 1]
           + 2000 * u[:, 0] + np.random.default_rng(1).normal(0, 5.0, sigma.size))
    center = np.array([0.5, 0.5])
    model = fit_local_model(u, sigma, tau, center)
    point = {p.name: p.from_unit(x) for p, x in zip(parameters, center, strict=True)}
    args = (model, parameters, point, model.values(center), target.tolerance, {})
    inverse = np.linalg.inv(model.jacobian())
    for error in (target.uncertainty, target.covariance):
        covariance = np.diag(error**2) if error.ndim == 1 else error
        expected_sd = np.sqrt(np.diag(inverse @ covariance @ inverse.T))
        report = identify(*args, error)
        for k, (parameter, found) in enumerate(zip(parameters, report.parameters,
                                                   strict=True)):
            width = parameter.to_unit(found.high) - parameter.to_unit(found.low)
            assert width == pytest.approx(2 * 1.96 * expected_sd[k], rel=0.1)
    alone = [r.high - r.low for r in identify(*args, target.uncertainty).parameters]
    correlated = [r.high - r.low for r in identify(*args, target.covariance).parameters]
    assert correlated != pytest.approx(alone, rel=0.1)


@pytest.mark.usefixtures("cli_doubles")
def test_plan_writes_the_target_as_used_for_a_lab_file_and_a_typed_target(tmp_path):
    data = quickstart_data()
    lab_rows().to_csv(tmp_path / "lab.csv", index=False)
    data["target"] = {"lab_tests": "lab.csv", "strength": "peak"}
    path = write_toml(tmp_path / "calibrate.toml", data)
    out = tmp_path / "plan"
    planned = CliRunner().invoke(calibrate_command.calibrate,
                                 [str(path), "--out", str(out), "--plan"])
    # The lab's residual c (about -400 Pa) is out of the double's reach: the plan ends with
    # UNREACHABLE (exit 6), target.json written before.
    assert planned.exit_code == 6, planned.output
    assert "unreachable: residual c" in planned.output
    written = json.loads((out / "target.json").read_text())
    fit = simulated_line(PEAK)
    assert written["phi_deg"] == pytest.approx(fit.phi_deg)
    assert written["c_se_pa"] == pytest.approx(fit.c_se_pa)
    assert written["phi_tol_deg"] == pytest.approx(max(half_width(fit.phi_ci_deg), 0.5))
    assert written["source"] == {"kind": "lab_tests", "file": str(tmp_path / "lab.csv"),
                                 "n_tests": SIGMA.size, "n_samples": 3}
    assert written["residual_phi_deg"] == pytest.approx(simulated_line(RESIDUAL).phi_deg)
    assert written["lab_lines"]["peak"]["n_used"] == SIGMA.size
    assert f"target: peak line of {tmp_path / 'lab.csv'}" in planned.output
    assert "target tolerances: phi_tol_deg = " in planned.output
    assert "pilot:" in planned.output
    typed = tmp_path / "typed"
    again = CliRunner().invoke(calibrate_command.calibrate,
                               [str(write_toml(tmp_path / "typed.toml", quickstart_data())),
                                "--out", str(typed), "--plan"])
    assert again.exit_code == 0, again.output
    written = json.loads((typed / "target.json").read_text())
    assert written["source"] == {"kind": "typed"}
    assert written["phi_deg"] == quickstart_data()["target"]["phi_deg"]
    assert "lab_lines" not in written and "target:" not in again.output


def density_rows(densities=(1601.0, 1597.5, 1604.2), others=1620.0) -> pd.DataFrame:
    """The lab rows with a bulk density: `densities` at 10 kPa (one per sample), `others` at
    the higher stresses (not matched), one cell left empty."""
    rows = lab_rows(residual=False)
    column = [others] * SIGMA.size
    column[:3] = densities
    rows["bulk_density_kg_m3"] = column
    rows.loc[SIGMA.size - 1, "bulk_density_kg_m3"] = None
    return rows


def test_a_density_column_is_the_density_target_with_its_error_and_tolerance(tmp_path):
    values = np.array([1601.0, 1597.5, 1604.2])
    resolved = resolve_target(load_config(lab_config(tmp_path, density_rows(tuple(values)))))
    target = resolved.config.target
    se = values.std(ddof=1) / math.sqrt(values.size)
    assert target.bulk_density_kg_m3 == pytest.approx(values.mean())
    assert target.bulk_density_se_kg_m3 == pytest.approx(se)
    assert target.bulk_density_normal_stress_pa == 10e3  # the lowest with a density
    t = stats.t.ppf(0.975, values.size - 1)
    assert target.bulk_density_tol_kg_m3 == pytest.approx(max(t * se, 0.005 * values.mean()))
    assert "bulk_density_tol_kg_m3" in resolved.derived
    messages = "\n".join(resolved.messages())
    assert "bulk density of" in messages and "the mean of 3 tests" in messages
    assert "8 bulk densities" in messages  # the 9 at higher stresses, one cell empty
    given = resolve_target(load_config(lab_config(
        tmp_path, density_rows(), {"bulk_density_tol_kg_m3": 20.0,
                                   "bulk_density_normal_stress_pa": 20e3})))
    assert given.config.target.bulk_density_kg_m3 == pytest.approx(1620.0)
    assert given.config.target.bulk_density_tol_kg_m3 == 20.0
    assert given.config.target.bulk_density_se_kg_m3 == 0.0  # 3 equal values


@pytest.mark.parametrize("target, rows, key, message", [
    ({"bulk_density_kg_m3": 1600.0, "bulk_density_tol_kg_m3": 10.0}, "density",
     "target.bulk_density_kg_m3", "comes from the bulk_density_kg_m3 column"),
    ({"bulk_density_tol_kg_m3": 10.0}, "plain", "target.bulk_density_tol_kg_m3",
     "no value in a column bulk_density_kg_m3"),
    ({"bulk_density_normal_stress_pa": 15e3}, "density",
     "target.bulk_density_normal_stress_pa", "no bulk density at that normal stress"),
    ({}, "one", "target.bulk_density_tol_kg_m3", "has one bulk density"),
    ({}, "densest", "target.lab_tests", "above the densest packing"),
    ({}, "negative", "target.lab_tests", "expected a density > 0 kg/m3"),
])
def test_a_bad_density_column_is_refused_naming_key_and_file(tmp_path, target, rows, key,
                                                             message):
    table = {"density": density_rows(), "plain": lab_rows(residual=False),
             "one": density_rows((1601.0, None, None)),
             "densest": density_rows((1601.0, 2000.0, 1600.0)),
             "negative": density_rows((1601.0, -3.0, 1600.0))}[rows]
    with pytest.raises(ConfigError) as refused:
        resolve_target(load_config(lab_config(tmp_path, table, target)))
    assert key in str(refused.value) and message in str(refused.value)
    assert "lab.csv" in str(refused.value) or key != "target.lab_tests"


# -- the Jenike sheet ----------------------------------------------------------------------------

LEVELS = (2e3, 4e3, 6e3, 8e3)


def sheet_samples(n=3, c=1000.0, tau_pre=7.2e3) -> list[SeedLocus]:
    rng = np.random.default_rng(n)
    return [SeedLocus(10e3 + rng.normal(0, 50), tau_pre + rng.normal(0, 80), LEVELS,
                      tuple(np.tan(np.radians(30)) * np.array(LEVELS) + c
                            + rng.normal(0, 100, len(LEVELS))))
            for _ in range(n)]


def locus_config(tmp_path, samples: list[SeedLocus], target: dict | None = None,
                 scene: dict | None = None) -> str:
    rows = []
    for k, seed in enumerate(samples):
        rows.append({"sample": f"cell {k}", "kind": "preshear",
                     "normal_stress_pa": seed.preshear_sigma_pa,
                     "shear_stress_pa": seed.preshear_tau_pa})
        rows += [{"sample": f"cell {k}", "kind": "failure", "normal_stress_pa": s,
                  "shear_stress_pa": t} for s, t in zip(seed.sigma_pa, seed.tau_pa, strict=True)]
    pd.DataFrame(rows).to_csv(tmp_path / "locus.csv", index=False)
    data = scene or tiny_data()
    data["shear"] |= {"procedure": "jenike", "preshear_normal_stress": 10e3,
                      "normal_stresses": list(LEVELS)}
    data["target"] = {"lab_yield_locus": "locus.csv"} | (target or {})
    return str(write_toml(tmp_path / "locus.toml", data))


@pytest.mark.parametrize("campaign", ["tiny.toml", "tiny_annular.toml"])
def test_a_lab_sheet_is_the_locus_a_simulated_locus_of_the_same_points_would_give(tmp_path,
                                                                                   campaign):
    """A Jenike sheet on the box, a ring shear tester's sheet on the annular cell."""
    samples = sheet_samples()
    simulated = evaluate_yield_locus(samples)
    scene = tomllib.loads((ROOT / "campaigns" / campaign).read_text())
    resolved = resolve_target(load_config(locus_config(tmp_path, samples, scene=scene)))
    target, values, se = resolved.config.target, simulated.values(), simulated.standard_errors
    assert resolved.locus.values() == pytest.approx(values, rel=1e-12)
    assert resolved.locus.standard_errors == pytest.approx(se, rel=1e-12)
    for key in ("sigma_c_pa", "ffc", "phi_e_deg"):
        assert getattr(target, key) == pytest.approx(values[key], rel=1e-12)
    assert target.sigma_c_se_pa == pytest.approx(se["sigma_c_pa"], rel=1e-12)
    assert target.ffc_se == pytest.approx(se["ffc"], rel=1e-12)
    assert target.phi_e_se_deg == pytest.approx(se["phi_e_deg"], rel=1e-12)
    assert target.estimate.phi_deg == pytest.approx(simulated.fit.phi_deg, rel=1e-12)
    assert target.estimate.c_se_pa == pytest.approx(simulated.fit.c_se_pa, rel=1e-12)
    assert set(target.locus_keys()) == {"sigma_c", "ffc", "phi_e"}
    problem = problem_of(replace_calibration(resolved.config))
    assert [t.name for t in problem.target.locus] == ["sigma_c", "ffc", "phi_e"]
    assert resolved.to_json()["lab_yield_locus"]["flowability"] == simulated.flowability()


def replace_calibration(config):
    from dataclasses import replace

    from yadecal.config import CalibrationSection
    from yadecal.parameter import Parameter
    return replace(config, calibration=CalibrationSection(
        parameters=(Parameter("friction_deg", 25, 10, 40),)))


def test_a_cohesionless_sheet_targets_phi_e_only_and_is_free_flowing(tmp_path):
    resolved = resolve_target(load_config(locus_config(tmp_path, sheet_samples(c=0.0))))
    assert resolved.locus.flowability() == "free flowing"
    assert set(resolved.config.target.locus_keys()) == {"phi_e"}
    assert any("free flowing" in note for note in resolved.notes)


def test_one_sample_needs_the_locus_tolerances_given(tmp_path):
    with pytest.raises(ConfigError) as refused:
        resolve_target(load_config(locus_config(tmp_path, sheet_samples(n=1))))
    assert refused.value.key == "target.sigma_c_tol_pa"
    given = {"sigma_c_tol_pa": 200.0, "ffc_tol": 0.3, "phi_e_tol_deg": 1.0}
    resolved = resolve_target(load_config(locus_config(tmp_path, sheet_samples(n=1), given)))
    assert resolved.config.target.ffc_tol == 0.3 and resolved.config.target.ffc_se == 0.0


# -- flowability and the flags of a locus, lab or simulated --------------------------------------

@pytest.mark.parametrize(("ffc", "name"), [(0.5, "not flowing"), (1.0, "very cohesive"),
                                           (3.9, "cohesive"), (4.0, "easy flowing"),
                                           (10.0, "free flowing"), (math.inf, "free flowing")])
def test_jenike_s_flowability_classes(ffc, name):
    assert flowability(ffc) == name


@pytest.mark.parametrize("c", [1e-12, -1e-12, 0.0])
def test_a_cohesionless_locus_is_free_flowing_whatever_the_sign_of_its_rounding(c):
    """Measured: ffc was inf or 1e16 depending on the sign of c's rounding noise."""
    levels = np.array(LEVELS)
    seeds = [SeedLocus(10e3, 6.2e3, LEVELS, tuple(np.tan(np.radians(30)) * levels + c))] * 2
    locus = evaluate_yield_locus(seeds)
    assert locus.mohr.sigma_c_pa == 0.0 and locus.mohr.ffc == math.inf
    data = locus.to_json()
    assert data["ffc"] is None and data["flowability"] == "free flowing"
    assert data["cohesive"] is False


def test_a_preshear_point_far_below_the_locus_is_flagged_and_one_on_it_is_not():
    low = evaluate_yield_locus(sheet_samples(tau_pre=0.15 * (np.tan(np.radians(30)) * 1e4
                                                             + 1e3)))
    assert low.to_json()["preshear_far_below_yield_locus"] is True
    assert not low.mohr.preshear_above_yield_locus
    on = evaluate_yield_locus(sheet_samples())
    assert on.to_json()["preshear_far_below_yield_locus"] is False



@pytest.mark.usefixtures("cli_doubles")
def test_calibrate_aims_at_the_lab_line_and_says_so(tmp_path):
    """A lab line measured on the double's line at friction 32 deg, cohesion 800 Pa: the
    calibration converges on it and its summary's target is the lab's fit."""
    data = quickstart_data()
    phi, c = AnalyticShearDouble().response({"friction_deg": 32.0, "cohesion": 800.0})
    rng = np.random.default_rng(3)
    rows = pd.DataFrame({"normal_stress_pa": SIGMA,
                         "peak_shear_stress_pa": np.tan(np.radians(phi)) * SIGMA + c
                         + rng.normal(0, 100.0, SIGMA.size)})
    rows.to_csv(tmp_path / "lab.csv", index=False)
    data["target"] = {"lab_tests": "lab.csv", "phi_tol_deg": 0.5}
    path = write_toml(tmp_path / "calibrate.toml", data)
    done = CliRunner().invoke(calibrate_command.calibrate, [str(path), "--out",
                                                            str(tmp_path / "out")])
    assert done.exit_code == 0, done.output
    fit = simulated_line(rows["peak_shear_stress_pa"].to_numpy())
    written = json.loads((tmp_path / "out" / "target.json").read_text())
    assert written["phi_deg"] == pytest.approx(fit.phi_deg)
    assert written["phi_tol_deg"] == 0.5 and written["derived_tolerances"] == ["c_tol_pa"]
    assert "status: CONVERGED" in done.output
    assert calibrate_command.TARGET_WITHOUT_ERRORS not in done.output


def test_derived_locus_tolerances_are_t_jackknife_errors_with_a_floor(tmp_path):
    samples = sheet_samples(n=4)
    resolved = resolve_target(load_config(locus_config(tmp_path, samples)))
    target, se = resolved.config.target, evaluate_yield_locus(samples).standard_errors
    t = stats.t.ppf(0.975, len(samples) - 1)
    assert target.phi_e_tol_deg == pytest.approx(max(t * se["phi_e_deg"], PHI_TOL_FLOOR_DEG))
    assert target.ffc_tol == pytest.approx(max(t * se["ffc"], 0.05 * target.ffc))
    assert {"sigma_c_tol_pa", "ffc_tol", "phi_e_tol_deg"} <= set(resolved.derived)
    shown = "\n".join(resolved.messages())
    assert "target: yield locus of" in shown and "ffc_tol = " in shown


def test_shear_prints_the_flowability_and_the_far_below_flag(tmp_path, capsys):
    low = evaluate_yield_locus(sheet_samples(tau_pre=1.5e3))
    (tmp_path / "yield_locus.json").write_text(json.dumps(low.to_json()))
    importlib.import_module("yadecal.cli.shear")._echo_yield_locus(tmp_path)
    printed = capsys.readouterr().out
    assert f"({low.flowability()}; 3 seed(s))" in printed
    assert "[pre-shear point far below the locus]" in printed
