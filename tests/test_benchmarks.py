"""The benchmarks' pure helpers on small fake data (the benchmarks themselves run YADE for
hours): every module imports, benchlib's config changes are validated, the store is read
through yadecal.sim.store, the reports are strict JSON."""

import argparse
import importlib
import json
import math
import os
import sys
import types
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from benchmarks import benchlib
from tests.test_plots import shear_log
from yadecal.config import ConfigError, load_config, parse_config
from yadecal.line.fitting import fit_failure_line
from yadecal.sim import runner
from yadecal.sim.runner import SCRIPT_FILE
from yadecal.sim.store import RESULT_FILE, RunStore, StoreKind, write_json_atomic

MODULES = ("benchlib", "calibration_noise", "calibration_width", "calibrators",
           "circular_cell", "common_consolidation", "density_effect",
           "comparison_plot", "comparison_report", "comparison_table", "failure_line",
           "init_cost", "lab_limit", "lab_sheet", "lip_share", "noise_compare", "overhead",
           "peak_estimators", "quasistatic", "ring_shear", "scaling", "speedup", "step_cost")


@pytest.fixture(scope="module")
def tiny():
    return load_config(benchlib.TINY)


def store_result(
    store: RunStore, kind: StoreKind, key: str, result: dict, script: str = ""
) -> Path:
    directory = store.fresh_directory(kind, key)
    if script:
        (directory / SCRIPT_FILE).write_text(script)
    write_json_atomic(directory / RESULT_FILE, result)
    return directory


@pytest.mark.parametrize("name", MODULES)
def test_every_benchmark_imports_without_path_changes(name):
    path = list(sys.path)
    module = importlib.import_module(f"benchmarks.{name}")
    assert sys.path == path
    assert name == "benchlib" or callable(module.main)


def test_no_benchmark_changes_the_import_path():
    for source in Path(benchlib.ROOT, "benchmarks").glob("*.py"):
        assert "sys.path.insert" not in source.read_text().replace(
            '"sys.path.insert" in line', "")  # lip_share reads YADE's launcher for it


def test_with_shear_is_validated_like_a_file(tiny):
    changed = benchlib.with_shear(tiny, repeats=1, normal_stresses=[10e3, 20e3])
    assert changed == replace(tiny, shear=replace(
        tiny.shear, repeats=1, normal_stresses=(10e3, 20e3)))
    with pytest.raises(ConfigError, match="shear.repeats"):
        benchlib.with_shear(tiny, repeats=0)
    with pytest.raises(ConfigError, match="shear.repeat"):
        benchlib.with_shear(tiny, repeat=2)  # a misspelt key is refused, not ignored
    timed = benchlib.varied(tiny, "yade", engine_timings=True, threads=2)
    assert timed.yade == replace(tiny.yade, engine_timings=True, threads=2)


def test_report_json_is_strict(tmp_path):
    text = benchlib.to_json({"a": math.nan, "b": np.float64(1.5), "c": np.int64(2),
                             "d": Path("/x"), "e": (1, math.inf)})
    assert json.loads(text) == {"a": None, "b": 1.5, "c": 2, "d": "/x", "e": [1, None]}


def test_report_saves_json_and_markdown(tmp_path):
    args = argparse.Namespace(quick=True, results_dir=tmp_path)
    info = {"nproc": 2, "cpu_model": "cpu", "yade_version": "y", "python": "3",
            "platform": "p", "load_average_start": [0.0, 0.0, 0.0], "git_commit": "abc",
            "git_dirty": False, "date_utc": "now"}
    report = benchlib.Report("fake", "Fake", args, info)
    report.add("Table", benchlib.table([{"x": 1.23456, "y": None, "z": True}]))
    json_path, md_path = report.save({"value": math.nan})
    data = json.loads(json_path.read_text())
    assert data["mode"] == "quick" and data["value"] is None and data["benchmark"] == "fake"
    assert "| 1.23 | - | yes |" in md_path.read_text()


def test_command_line_names_a_module_run(monkeypatch):
    main = types.ModuleType("__main__")
    main.__spec__ = types.SimpleNamespace(name="benchmarks.fake")
    monkeypatch.setitem(sys.modules, "__main__", main)
    monkeypatch.setattr(sys, "argv", ["/somewhere/benchmarks/fake.py", "--quick"])
    assert benchlib.command_line().endswith(" -m benchmarks.fake --quick")


def test_sample_runs_from_results_or_file_times(tmp_path):
    store = RunStore(tmp_path / "runs")
    store_result(store, StoreKind.SAMPLES, "a", {"status": "ok", "wall_time_s": 4.0})
    late = store_result(store, StoreKind.SAMPLES, "b", {"status": "ok"}, script="x")
    os.utime(late / SCRIPT_FILE, (1000.0, 1000.0))
    os.utime(late / RESULT_FILE, (1012.5, 1012.5))
    store_result(store, StoreKind.TESTS, "t", {"status": "ok", "wall_time_s": 9.0})
    assert benchlib.sample_runs(store) == [
        {"key": "a", "status": "ok", "wall_time_s": 4.0},
        {"key": "b", "status": "ok", "wall_time_s": 12.5},
    ]


def test_fmt_and_spread():
    assert [benchlib.fmt(v) for v in (None, True, 3, math.nan, 12345678.0, 0.5)] == [
        "-", "yes", "3", "-", "1.23e+07", "0.5"]
    assert benchlib.median([1.0, math.nan, 3.0]) == 2.0
    assert benchlib.spread([2.0, None, 1.0]) == (1.0, 2.0)


def test_quasistatic_reads_an_output_directory(tmp_path, tiny):
    from benchmarks import quasistatic

    store = RunStore.of_output(tmp_path)
    for key, sigma, inertial in (("k1", 10e3, 2e-3), ("k2", 30e3, 1e-3)):
        store_result(store, StoreKind.TESTS, key, {
            "key": key, "status": "ok", "normal_stress_pa": sigma, "seed": 1,
            "inertial_number": inertial, "timestep_s": 1e-6, "critical_timestep_s": 2e-6,
            "phases": {"shear_s": 10.0}, "wall_time_s": 20.0},
            script="VELOCITY = 0.01  # m/s\n")
    store_result(store, StoreKind.SAMPLES, "s", {"status": "ok"})
    found = quasistatic.collect(tmp_path)
    assert [r["key"] for r, _ in found] == ["k1", "k2"]
    rows = quasistatic._rows(found, tiny, 1e-3)
    assert rows[0]["velocity_m_s"] == 0.01 and rows[0]["velocity_factor"] == 0.5
    line, text = quasistatic._line(rows, 1e-3)
    assert line["binding_normal_stress_pa"] == 10e3 and not line["all_within_bound"]
    assert line["max_velocity_m_s"] == pytest.approx(0.005)
    assert "2.00x too fast" in text
    # any result below a directory that is not an output (e.g. a benchmark's --workdir)
    assert [r["key"] for r, _ in quasistatic.collect(tmp_path.parent)] == ["k1", "k2"]


def test_peak_estimators_read_the_tests_of_an_output(tmp_path):
    from benchmarks import peak_estimators

    store = RunStore.of_output(tmp_path)
    for seed, sigma in ((1, 10e3), (2, 10e3), (1, 20e3), (2, 20e3)):
        directory = store_result(store, StoreKind.TESTS, f"k{seed}-{sigma:g}", {
            "status": "ok", "normal_stress_pa": sigma, "seed": seed})
        shear_log(sigma * (1 + 0.05 * seed)).to_csv(directory / "force_log.csv", index=False)
        (directory / "scene.json").write_text(json.dumps({"mean_diameter_m": 1e-3}))
    store_result(store, StoreKind.TESTS, "failed", {"status": "crashed"})
    tests = peak_estimators.tests_of(tmp_path)
    assert len(tests) == 4 and tests[0]["diameter"] == 1e-3
    found = peak_estimators.estimates(tests)
    assert set(found) == set(peak_estimators.variants())
    assert 0 < peak_estimators.pooled_relative_sd(found["largest_row"]) < 0.1


def test_calibrators_helpers(tmp_path, tiny):
    from benchmarks import calibrators

    store = RunStore(tmp_path)
    store_result(store, StoreKind.SAMPLES, "a", {"status": "ok"})
    store_result(store, StoreKind.SAMPLES, "b", {"status": "ok"})
    problem = types.SimpleNamespace(target=types.SimpleNamespace(
        phi_deg=30.0, c_pa=1e3, phi_tol_deg=1.0, c_tol_pa=100.0), max_simulations=60,
        tests_per_line=4)
    counter = calibrators.Counter(None, store, problem)
    assert counter.samples == 2
    assert counter.score(31.0, 1050.0) == 1.0 and counter.score(math.nan, 0) == 1000.0
    # A line's YADE seconds are its tests' own, whether they ran now or came from the store.
    record = types.SimpleNamespace
    line = types.SimpleNamespace(n_run=1, records=[record(result={"wall_time_s": 30.0}),
                                                   record(result={"wall_time_s": 12.5})])
    counter.evaluator = lambda points, replicates: [types.SimpleNamespace(
        n_tests=2, line=line, phi_deg=31.0, c_pa=1e3) for _ in points]
    counter([{"friction_deg": 30.0}, {"friction_deg": 31.0}])
    assert (counter.tests, counter.tests_run, counter.test_seconds) == (4, 2, 85.0)
    parameter = types.SimpleNamespace
    parameters = [parameter(name="friction_deg", min=10.0, max=40.0, start=30.0),
                  parameter(name="cohesion", min=0.0, max=2e5, start=5e4)]
    scaled = calibrators.Scaled(parameters)
    assert scaled.point([0.5, 2.0]) == {"friction_deg": 25.0, "cohesion": 2e5}
    np.testing.assert_allclose(scaled.u({"friction_deg": 25.0, "cohesion": 5e4}), [0.5, 0.25])
    problem.parameters = parameters
    starts = calibrators.start_points(problem, 3)
    assert starts[0] == {"friction_deg": 30.0, "cohesion": 5e4} and len(starts) == 3
    args = argparse.Namespace(max_simulations=None, quick=True)
    assert calibrators.budgets_of(args, problem, ["yadecal", "cma"]) == {"yadecal": 12, "cma": 4}
    args.quick = False
    assert calibrators.budgets_of(args, problem, ["cma"]) == {"cma": 60}
    runs = [{"method": "cma", "tests": t, "wall_s": w, "success": s, "yade_processes": t,
             "yade_test_hours": t / 100, "budget": 60}
            for t, w, s in ((8, 10.0, True), (12, 30.0, False))]
    summary = calibrators._summary(runs, ["cma", "grainlearning"], {"grainlearning": "no"})
    assert summary[0]["tests_median"] == 10 and summary[0]["successes"] == 1
    assert summary[0]["yade_test_hours_median"] == pytest.approx(0.1)
    assert summary[1]["runs"] == 0


def test_calibrators_truth_and_pilot_helpers():
    from benchmarks import calibrators

    assert calibrators.parse_truth("friction_deg=20, cohesion=1e5") == {
        "friction_deg": 20.0, "cohesion": 1e5}
    assert calibrators.parse_truth(None) == {}
    for bad in ("friction_deg", "friction_deg=x", "=3"):
        with pytest.raises(ValueError):
            calibrators.parse_truth(bad)
    # 13 tests over 4 normal stresses: 4 repeats; never below the config's, capped with a note
    assert calibrators.pilot_repeats(13, 4, 2, 8) == (4, None)
    assert calibrators.pilot_repeats(3, 4, 2, 8) == (2, None)
    repeats, note = calibrators.pilot_repeats(66, 4, 2, 8)
    assert repeats == 8 and "17 repeats" in note
    truth = {"friction_deg": 20.0, "cohesion": 1e5}
    final = {"friction_deg": 24.4, "cohesion": 9.85e4}
    columns = calibrators.truth_columns(
        final, {"friction_deg": [22.6, 25.1], "cohesion": [9.5e4, 1.02e5]}, truth)
    assert columns == {"truth_error": "friction_deg+4.4, cohesion-1.5e+03",
                       "truth_in_interval": "friction_deg no, cohesion yes"}
    assert calibrators.truth_columns(final, None, truth)["truth_in_interval"] is None
    assert calibrators.truth_columns(None, None, truth)["truth_error"] is None


def test_calibrators_resume_reads_finished_runs_and_refuses_other_settings(tmp_path):
    from benchmarks import calibrators

    args = argparse.Namespace(quick=False, pilot=True, max_repeats=8, truth={}, nm_step=0.15,
                              cma_sigma0=0.2, cma_popsize=None, cma_seed=1, gl_samples=7,
                              jobs=2, max_simulations=None)
    settings = calibrators.settings_of(args, "config", ["cma"], [{"a": 1.0}], "abc")
    calibrators.check_settings(tmp_path, settings)
    calibrators.check_settings(tmp_path, settings)  # the same settings: continue
    with pytest.raises(SystemExit, match=r"\(code_sha256\)"):  # other code: its rows are stale
        calibrators.check_settings(
            tmp_path, calibrators.settings_of(args, "config", ["cma"], [{"a": 1.0}], "def"))
    args.cma_seed = 2
    other = calibrators.settings_of(args, "config", ["cma"], [{"a": 1.0}], "abc")
    with pytest.raises(SystemExit, match="cma_seed"):
        calibrators.check_settings(tmp_path, other)
    rows = tmp_path / "rows"
    finished = rows / "cma" / "start0"
    finished.mkdir(parents=True)
    (finished / "run.json").write_text(json.dumps({"method": "cma", "tests": 8}))
    # A finished row is read back from the rows directory, whatever the store directory
    # holds (a new machine has none): no evaluator, config or problem is touched.
    assert calibrators.run_one("cma", 0, {}, 60, None, None, tmp_path / "stores", rows,
                               args) == {"method": "cma", "tests": 8}


def test_comparison_report_publishes_rows_finished_out_of_order(tmp_path, monkeypatch):
    """A row finished by another process (start 2 before start 1) is in the report, the run
    still to go is not, and nothing runs; rows of other code are refused."""
    from benchmarks import calibrators, comparison_report

    config = benchlib.ROOT / "benchmarks" / "configs" / "comparison_600.toml"
    kept = benchlib.ROOT / "benchmarks" / "results" / "calibrators_600_240_runs" / "pilot.json"
    argv = ["comparison_report", "--config", str(config), "--pilot", "--methods", "yadecal,cma",
            "--resume", str(tmp_path / "stores"), "--name", "cmp", "--results-dir",
            str(tmp_path)]
    monkeypatch.setattr(sys, "argv", argv)
    measured = json.loads((kept.parent.parent / "calibrators_600_240.json").read_text())
    monkeypatch.setattr(benchlib, "machine", lambda executable: dict(measured["machine"]))
    args, methods = calibrators.arguments()
    problem = calibrators.problem_of(load_config(config))
    rows = tmp_path / "cmp_runs"
    rows.mkdir()
    calibrators.check_settings(rows, calibrators.settings_of(
        args, config.read_text(), methods, calibrators.start_points(problem, 3),
        calibrators.code_sha256()))
    (rows / "pilot.json").write_text(kept.read_text())
    for method, start, success in (("yadecal", 0, True), ("cma", 0, False), ("cma", 2, True)):
        (rows / method / f"start{start}").mkdir(parents=True)
        (rows / method / f"start{start}" / "run.json").write_text(json.dumps({
            "method": method, "start": start, "success": success, "tests": 96,
            "budget": 192, "wall_s": 1.0, "yade_test_hours": 0.5,
            "yade_processes": 96}))
    comparison_report.main()
    report = json.loads((tmp_path / "cmp.json").read_text())
    assert [(r["method"], r["start"]) for r in report["runs"]] == [
        ("yadecal", 0), ("cma", 0), ("cma", 2)]
    assert report["tests_per_line"] == 12 and report["pilot"]["repeats"] == 3
    assert not (tmp_path / "stores").exists()
    monkeypatch.setattr(calibrators, "code_sha256", lambda: "other code")
    with pytest.raises(SystemExit, match="code_sha256"):
        comparison_report.main()


def test_code_hash_follows_the_code_not_the_docs(tmp_path):
    """The rows' code hash changes with the package, the templates and the benchmark, and
    not with anything else (a README, a result), so committed rows outlive doc commits."""
    from benchmarks import calibrators

    for name in ("yadecal/a.py", "templates/shear.py.j2", "benchmarks/calibrators.py",
                 "benchmarks/benchlib.py", "README.md", "benchmarks/results/x.json"):
        (tmp_path / name).parent.mkdir(parents=True, exist_ok=True)
        (tmp_path / name).write_text("one")
    first = calibrators.code_sha256(tmp_path)
    (tmp_path / "README.md").write_text("two")
    (tmp_path / "benchmarks/results/x.json").write_text("two")
    assert calibrators.code_sha256(tmp_path) == first
    for name in ("yadecal/a.py", "templates/shear.py.j2", "benchmarks/calibrators.py"):
        (tmp_path / name).write_text("changed")
        changed = calibrators.code_sha256(tmp_path)
        assert changed != first
        first = changed


@pytest.mark.parametrize("path", sorted((benchlib.ROOT / "benchmarks" / "configs").glob("*.toml")),
                         ids=lambda p: p.name)
def test_benchmark_configs_are_valid(path):
    """Every shipped benchmark config loads (load_config raises on any bad key), and one
    with a [calibration] section makes a calibration problem (a lab file's target read)."""
    from yadecal.calibration.target.lab_target import resolve_target
    from yadecal.calibration.target.problem import problem_of

    config = resolve_target(load_config(path)).config
    if config.calibration is not None:
        assert problem_of(config).tests_per_line == len(config.shear.normal_stresses) * (
            config.shear.repeats)


def test_comparison_scene_has_the_proportions_issue_14_asks_for():
    """About 600 spheres, the box at least 8 largest diameters wide and long."""
    for name in ("comparison_600.toml", "comparison_600_target.toml"):
        config = load_config(benchlib.ROOT / "benchmarks" / "configs" / name)
        diameter = 2 * config.particles.radius * (1 + config.particles.radius_rel_fuzz)
        assert 500 <= config.particles.count <= 700
        assert min(config.box.length, config.box.width) / diameter >= 8


def test_failure_line_compares_fits():
    from benchmarks import failure_line

    sigma = np.repeat([10e3, 20e3, 30e3], 2)
    tau = 0.6 * sigma + 1e3 + np.tile([-100.0, 100.0], 3)
    fit = fit_failure_line(sigma, tau)
    line = types.SimpleNamespace(fits={"peak": fit}, fit_errors={"residual": "too few"})
    rows = failure_line._compare(line, line)
    assert rows[0]["identical"] and rows[0]["agree_within_ci"]
    assert rows[1] == {"strength": "residual", "identical": None, "agree_within_ci": None,
                       "error": "too few"}
    assert failure_line._inside(1.0, (math.nan, 2.0)) is None


def test_overhead_summary_pairs_runs_with_the_direct_one():
    from benchmarks import overhead

    runs = [{"repetition": r, "variant": v, "wall_s": w, "in_process_s": 0.1, "status": "ok",
             "peak_shear_stress_pa": 5.0}
            for r, (d, y) in enumerate(((10.0, 11.0), (12.0, 12.5)))
            for v, w in (("python3_direct", d), ("yadecal_own_sample", y))]
    rows = {r["variant"]: r for r in overhead._summarize(runs, ["python3_direct",
                                                                  "yadecal_own_sample"])}
    assert rows["yadecal_own_sample"]["overhead_s"] == pytest.approx(0.75)
    assert rows["yadecal_own_sample"]["ratio_to_direct"] == pytest.approx(11.75 / 11.0)


def test_scaling_helpers(tiny):
    from benchmarks import scaling

    config, flag = scaling.scaled_config(tiny, 600)
    assert flag is None and config.particles.count == 600
    assert scaling.fill(config) == pytest.approx(scaling.fill(tiny))
    small, flag = scaling.scaled_config(tiny, 300)
    assert "validity limit" in flag and small.particles.count == 300
    rows = [{"count": n, "status": "ok", "wall_s": n / 100, "prepare_s": None,
             "consolidate_s": None, "shear_s": (n / 100) ** 2,
             "phases": {"shear_s": 4.0, "engine_s": {"shear": {"InteractionLoop": 3.0,
                                                                "other": 0.5}}}}
            for n in (300, 600)]
    exponents = scaling._exponents(rows)
    assert exponents == {"wall_s": pytest.approx(1.0), "shear_s": pytest.approx(2.0)}
    share = scaling._engine_shares(rows)[0]
    assert share["InteractionLoop_pct"] == 75.0 and share["python_pct"] == 12.5


def test_speedup_peaks_against_the_seed_spread():
    from benchmarks import speedup

    def line(version, peaks):
        return {"kind": "line", "version": version, "peaks_pa": peaks, "seeds": [1, 2, 1, 2],
                "normal_stresses_pa": [1.0, 1.0, 2.0, 2.0]}

    text = speedup._peaks([line("old", [10.0, 12.0, 20.0, 22.0]),
                           line("new", [11.0, 13.0, 21.0, 23.0])])
    assert "mean new - old: 1 Pa over 4 tests" in text


def test_common_consolidation_pairs(tmp_path):
    from benchmarks import common_consolidation as cc

    rng = np.random.default_rng(3)
    by_key = {}
    for seed in range(1, 6):
        for name in ("own_low", "own_high", "common_high"):
            result = {"status": "ok", "peak_shear_stress_pa": 1e4 + rng.normal(0, 500)}
            by_key[(name, seed)] = runner.TestRecord(result, tmp_path, False)
    rows = cc.paired_rows(by_key, list(range(1, 6)), "peak", 2e4)
    assert rows[0]["d_own"] == pytest.approx(rows[0]["own_high"] - rows[0]["own_low"])
    summary = cc.summarize(rows)
    lo, hi = summary["ratio_90ci"]
    assert summary["n_seeds"] == 5 and lo <= summary["ratio_common_over_own"] <= hi


def test_common_consolidation_tests_are_valid_configs():
    from benchmarks import common_consolidation as cc

    config = load_config(cc.CONFIG)
    args = argparse.Namespace(seeds=2, frictions=(20.0, 24.0), stress=20e3)
    tests = cc.tests_of(args, config)
    assert len(tests) == 6
    common = tests[("common_high", 1)].config
    assert common.preparation.consolidate_at_friction
    assert common.material.friction_deg == 24.0


def test_comparison_plot_draws_every_run_and_refuses_an_empty_report(tmp_path):
    from benchmarks import comparison_plot

    def trace(points):
        return [{"point": {"friction_deg": f, "cohesion": c}, "score": s, "tests_so_far": 12 * k}
                for k, (f, c, s) in enumerate(points, start=1)]

    report = {
        "benchmark": "calibrators", "config": "benchmarks/configs/comparison_600.toml",
        "tests_per_line": 12, "truth": {"friction_deg": 20.0, "cohesion": 1e5},
        "starts": [{"friction_deg": 28.0, "cohesion": 3.3e4}],
        "runs": [
            {"method": "yadecal", "start": 0, "success": True, "tests": 24,
             "yadecal_status": "CONVERGED", "final_parameters": {"friction_deg": 21.0,
                                                                 "cohesion": 9e4},
             "trace": trace([(28.0, 3.3e4, 3.0), (21.0, 9e4, 0.8)])},
            {"method": "cma", "start": 0, "success": False, "tests": 36, "best_point":
             {"friction_deg": 30.0, "cohesion": 1e4},
             "trace": trace([(30.0, 1e4, 1000.0), (25.0, 5e4, 2.0), (26.0, 2e4, 1.5)])},
        ],
    }
    path = tmp_path / "comparison.png"
    comparison_plot.plot(report, path)
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    with pytest.raises(SystemExit, match="no finished runs"):
        comparison_plot.plot({**report, "runs": []}, path)


def _comparison(outcomes: dict[str, list[tuple[bool, int]]], starts: int = 3) -> dict:
    """A calibrators report with runs of the given (success, tests), start by start."""
    runs = [
        {"method": method, "start": start, "success": success, "tests": tests,
         "best_score": None if success else 2.5, "yadecal_status": "CONVERGED" if success
         else "NOISE_FLOOR", "final_parameters": {"friction_deg": 20.0, "cohesion": 1e5},
         "truth_in_interval": "friction_deg yes, cohesion yes"}
        for method, results in outcomes.items() for start, (success, tests) in enumerate(results)
    ]
    return {"runs": runs, "budgets": {method: 192 for method in outcomes},
            "starts": [{"friction_deg": 28.0, "cohesion": 33333.0}] * starts}


def test_comparison_table_judges_the_goal_on_censored_medians():
    from benchmarks import comparison_table as ct

    failed = [(False, 192)] * 3
    met = _comparison({"yadecal": [(True, 72), (True, 96), (False, 192)], "nelder-mead": failed,
                       "cma": [(True, 180), (False, 192), (False, 192)]})
    assert "goal: met against cma" in ct.verdict(met)
    # the better black-box converges in 150: yadecal's 96 is more than half of it
    faster = _comparison({"yadecal": [(True, 72), (True, 96), (True, 120)],
                          "nelder-mead": [(True, 140), (True, 150), (True, 160)], "cma": failed})
    assert "goal: not met against nelder-mead" in ct.verdict(faster)
    # a lower success rate fails the goal however few tests the successes took
    rarer = _comparison({"yadecal": [(True, 24), (False, 192), (False, 192)],
                         "nelder-mead": [(True, 180), (True, 190), (False, 192)], "cma": failed})
    assert "goal: not met" in ct.verdict(rarer) and "success rate lower" in ct.verdict(rarer)
    # the black-box methods never converge within the budget: 120 is not half of "more than
    # 192", nor shown to be more
    unknown = _comparison({"yadecal": [(True, 72), (True, 120), (False, 192)],
                           "nelder-mead": failed, "cma": failed})
    assert "goal: not shown against" in ct.verdict(unknown)
    assert "above 240" in ct.verdict(unknown)
    partial = _comparison({"yadecal": [(True, 72)], "nelder-mead": [], "cma": []})
    assert "not judged yet, 8 of 9 runs to go" in ct.verdict(partial)
    assert "cma: no finished run yet" in ct.verdict(partial) and "nan" not in ct.verdict(partial)
    assert ct.censored_median(partial["runs"], 192) == (72.0, False)
    assert ct.censored_median([{"success": True, "tests": 72}, {"success": False, "tests": 192}],
                              192) == (132.0, True)
    # runs to go that cannot change the verdict: both black-box methods have failed twice,
    # so their medians exceed the budget whatever their third runs give
    settled = {**_comparison({"yadecal": [(True, 72), (False, 192), (True, 84)],
                              "nelder-mead": [(False, 192)] * 2, "cma": [(False, 192)] * 2}),
               "tests_per_line": 12}
    assert "goal: met, whatever the 2 of 9 runs to go give" in ct.verdict(settled)
    # yadecal's third run could still fail: then its median is censored too, and not met
    open_ = {**_comparison({"yadecal": [(True, 72), (False, 192)],
                            "nelder-mead": [(False, 192)] * 2, "cma": [(False, 192)] * 2}),
             "tests_per_line": 12}
    assert "goal: not judged yet, 3 of 9 runs to go" in ct.verdict(open_)
    assert ct.decided_early({"yadecal": open_["runs"][:2], "cma": []}, 3,
                            {"yadecal": 192, "cma": 192}, 12) is None
    assert len(ct.table(met).splitlines()) == 2 + 9
    assert "| 0 (28 deg, 33333 Pa) | yadecal | CONVERGED | 72 |" in ct.table(met)


def test_lab_limit_carries_the_target_error_through_the_slopes():
    """Uncoupled slopes: each width is 2 z se / slope over the range, in the linear scale."""
    from benchmarks.lab_limit import lab_limited_widths
    from yadecal.calibration.target.problem import Parameter

    parameters = (Parameter("friction_deg", 20, 5, 45), Parameter("cohesion", 1e5, 0, 1e6))
    calibration = {
        "jacobian_columns": ["friction_deg", "cohesion"], "jacobian_rows": ["phi_deg", "c_pa"],
        "jacobian": [[0.5, 0.0], [0.0, 0.1]],
        "parameters": {"friction_deg": 20.0, "cohesion": 1e5},
        "target": {"phi_se_deg": 1.0, "c_se_pa": 500.0, "phi_c_cov_deg_pa": 0.0},
    }
    widths = lab_limited_widths(calibration, parameters)
    assert widths["friction_deg"] == pytest.approx(2 * 1.96 * 1.0 / 0.5 / 40, rel=1e-6)
    assert widths["cohesion"] == pytest.approx(2 * 1.96 * 500 / 0.1 / 1e6, rel=1e-6)
    # a density of its own error beside the line: friction's two estimates combine
    calibration |= {"jacobian_rows": ["phi_deg", "c_pa", "bulk_density"],
                    "jacobian": [[0.5, 0.0], [0.0, 0.1], [-2.0, 0.0]]}
    calibration["target"] |= {"bulk_density_se_kg_m3": 4.0}
    combined = 1 / math.sqrt((0.5 / 1.0) ** 2 + (2.0 / 4.0) ** 2)
    widths = lab_limited_widths(calibration, parameters)
    assert widths["friction_deg"] == pytest.approx(2 * 1.96 * combined / 40, rel=1e-6)
    assert widths["cohesion"] == pytest.approx(2 * 1.96 * 500 / 0.1 / 1e6, rel=1e-6)


def test_the_three_parameter_target_comes_from_the_truth_line_and_loads(tmp_path):
    from benchmarks import three_target
    from yadecal.calibration.target.problem import problem_of
    from yadecal.config import load_config

    def fit(phi, c):
        return {"phi_deg": phi, "c_pa": c, "phi_se_deg": 0.8, "c_se_pa": 500.0,
                "slope": math.tan(math.radians(phi)), "slope_c_cov": -1e-2}

    line = {"peak": fit(25.0, 6000.0), "residual": fit(26.0, -100.0),
            "bulk_density_kg_m3": {"20000.0": {"mean": 1550.0, "sd": 4.0, "n": 4},
                                   "10000.0": {"mean": 1540.0, "sd": 6.0, "n": 4}}}
    (tmp_path / "line.json").write_text(json.dumps(line))
    out = tmp_path / "calibration.toml"
    base = benchlib.ROOT / "benchmarks/configs/astm_three_calibration.toml"
    three_target.main([str(tmp_path / "line.json"), str(base), str(out)])
    target = problem_of(load_config(out)).target
    assert target.residual.c_pa == 0.0 and target.residual.c_tol_pa == 500.0
    assert abs(target.estimate.phi_c_cov_deg_pa) <= 0.8 * 500.0
    assert (target.density.value, target.density.normal_stress_pa) == (1540.0, 10000.0)
    assert target.density.se == 3.0 and target.density.tolerance == 15.4
    assert [p.name for p in problem_of(load_config(out)).parameters] == [
        "friction_deg", "rolling_eta", "cohesion"]


def test_density_effect_pools_the_noise_and_gives_each_effect_per_unit():
    from benchmarks.density_effect import study

    samples = {10.0: np.array([1430.0, 1434.0, 1438.0]), 20.0: np.array([1400.0, 1402.0, 1404.0])}
    means, effects, noise = study(samples)
    assert [m["mean_kg_m3"] for m in means] == [1434.0, 1402.0]
    assert noise["dof"] == 4 and noise["noise_kg_m3"] == pytest.approx(math.sqrt(40 / 4))
    assert effects[0]["per_unit_kg_m3"] == pytest.approx(-3.2)
    se = math.sqrt(10.0) * math.sqrt(2 / 3) / 10
    assert effects[0]["se_per_unit"] == pytest.approx(se, abs=0.005)
    assert noise["ci95"][0] < noise["noise_kg_m3"] < noise["ci95"][1]


@pytest.mark.parametrize("across", [10, 20])
def test_circular_cell_scenes_have_one_area_and_astm_proportions(across):
    from benchmarks.circular_cell import cell_data, mean_interval

    configs = {kind: parse_config(cell_data(kind, across, 3), f"{kind}.toml")
               for kind in ("box", "circular")}
    box, circle = configs["box"].box, configs["circular"].box
    assert box.area() == pytest.approx(circle.area(), rel=1e-12)
    largest = configs["box"].particles.largest_diameter()
    assert circle.diameter == pytest.approx(across * largest)
    assert box.height == circle.height == pytest.approx(6 * largest)
    assert configs["box"].particles.count == configs["circular"].particles.count
    mean, low, high = mean_interval([1.0, 2.0, 3.0])
    assert mean == 2.0 and low < 2.0 < high


def test_ring_shear_scenes_have_astm_proportions_and_the_same_procedure():
    from benchmarks.ring_shear import cell_data
    scenes = {kind: parse_config(cell_data(kind, 3), kind) for kind in ("circular", "annular")}
    for config in scenes.values():
        largest = config.particles.largest_diameter()
        assert config.box.narrowest() >= 10 * largest and config.box.height >= 6 * largest
        assert config.shear.procedure == "jenike" and config.shear.repeats == 3
    circular, annular = scenes["circular"], scenes["annular"]
    assert circular.box.narrowest() == pytest.approx(annular.box.narrowest())
    assert circular.material == annular.material
    assert circular.shear.normal_stresses == annular.shear.normal_stresses


def test_ring_shear_costs_a_locus_once_per_seed_and_each_point_once(tmp_path):
    from benchmarks.ring_shear import seed_costs
    phases = {"consolidate_s": 2.0, "preshear_s": 10.0, "consolidate_steps": 100,
              "preshear_steps": 1000, "unload_s": 1.0, "shear_s": 5.0, "unload_steps": 10,
              "shear_steps": 500, "preshear": {"travel_m": 0.006}}
    for k, seed in enumerate((1, 1, 2)):
        run = tmp_path / "runs" / "tests" / f"t{k}"
        run.mkdir(parents=True)
        (run / "result.json").write_text(json.dumps(
            {"status": "ok", "seed": seed, "n_particles": 100, "phases": phases}))
    costs = seed_costs(tmp_path)
    assert costs[1]["core_s"] == 2.0 + 10.0 + 2 * 6.0 and costs[1]["points"] == 2
    assert costs[2]["core_s"] == 2.0 + 10.0 + 6.0 and costs[2]["steps"] == 1100 + 510
