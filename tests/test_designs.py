"""Designs and campaign files without YADE: expansion, validation, planning, status, plots."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from click.testing import CliRunner

from tests.conftest import ROOT, stand_in_command, tiny_data
from yadecal.campaign.designs import Grid, LatinHypercube, OneAtATime, parse_design
from yadecal.campaign.plan import plan, unique_tests
from yadecal.campaign.plots import plot_maps, plot_parameters
from yadecal.campaign.run import CampaignRun, points_table
from yadecal.campaign.spec import load_campaign, parse_campaign
from yadecal.cli import main
from yadecal.config import ConfigError, ExecutorSection, JobqueueSection
from yadecal.line.failure_line import fit_records
from yadecal.sim import runner
from yadecal.sim.engine import YadeEngine
from yadecal.sim.store import file_lock, write_json_atomic

CAMPAIGNS = ROOT / "campaigns"
NUMERIC = {"material.friction_deg": 25.0, "material.rolling_eta": 0.0, "material.cohesion": 0.0,
           "material.normal_cohesion": 0.0, "material.shear_cohesion": 0.0,
           "particles.count": 300, "shear.velocity": 0.02}
TINY_COUNT = tiny_data()["particles"]["count"]
ENGINE = YadeEngine("yade", "python3", "/nowhere", "2023.02a")  # keys need only the version


def campaign(design: dict, **extra) -> dict:
    return {"base": "tiny.toml", "design": design, **extra}


def parse(data: dict):
    return parse_campaign(data, "c.campaign.toml", CAMPAIGNS)


def error(data: dict) -> ConfigError:
    with pytest.raises(ConfigError) as caught:
        parse(data)
    return caught.value


def test_grid_is_the_product_with_the_last_parameter_fastest():
    design = parse_design({"kind": "grid", "values": {
        "material.friction_deg": [20, 30], "material.rolling_eta": [0, 0.1, 0.2]}}, "f", NUMERIC)
    assert isinstance(design, Grid)
    points = design.points()
    assert len(points) == 6
    assert [tuple(p.values()) for p in points[:4]] == [(20, 0), (20, 0.1), (20, 0.2), (30, 0)]
    assert design.points() == points


def test_latin_hypercube_is_stratified_within_bounds_and_seeded():
    table = {"kind": "lhs", "n": 8, "seed": 3,
             "bounds": {"material.friction_deg": [10, 40], "shear.velocity": [0.01, 0.05]}}
    design = parse_design(table, "f", NUMERIC)
    assert isinstance(design, LatinHypercube)
    points = design.points()
    assert len(points) == 8 and design.points() == points
    for key, (low, high) in design.bounds.items():
        values = np.array([p[key] for p in points])
        assert ((values >= low) & (values <= high)).all()
        strata = np.floor((values - low) / (high - low) * 8).astype(int)
        assert sorted(strata) == list(range(8)), key  # one point in each eighth
    other = parse_design(table | {"seed": 4}, "f", NUMERIC).points()
    assert other != points


def test_latin_hypercube_rounds_integer_keys():
    design = parse_design({"kind": "lhs", "n": 5, "bounds": {"particles.count": [250, 300]}},
                          "f", NUMERIC)
    counts = [p["particles.count"] for p in design.points()]
    assert all(isinstance(c, int) and 250 <= c <= 300 for c in counts)


def test_one_at_a_time_counts_the_base_once():
    levels = {"material.friction_deg": [15, 25, 35], "material.rolling_eta": [0.1, 0.3]}
    design = parse_design({"kind": "one_at_a_time", "levels": levels}, "f", NUMERIC)
    assert isinstance(design, OneAtATime)
    points = design.points()
    # 1 + (3 + 2) levels, minus friction 25, which is the base
    assert len(points) == 1 + 5 - 1
    assert points[0] == {"material.friction_deg": 25.0, "material.rolling_eta": 0.0}
    assert [design.moved(p) for p in points] == [None] + ["material.friction_deg"] * 2 + [
        "material.rolling_eta"] * 2
    assert points[3] == {"material.friction_deg": 25.0, "material.rolling_eta": 0.1}


@pytest.mark.parametrize(("design", "key", "words"), [
    ({"kind": "gird", "values": {}}, "design.kind", "did you mean 'grid'"),
    ({"values": {}}, "design.kind", "missing required key"),
    ({"kind": "grid"}, "design.values", "missing required table"),
    ({"kind": "grid", "levels": {}}, "design.levels", "unknown key for kind 'grid'"),
    ({"kind": "grid", "values": {"material.friction": [20]}},
     'design.values."material.friction"', "did you mean 'material.friction_deg'"),
    ({"kind": "grid", "values": {"material": {"friction_deg": [20]}}},
     "design.values.material", 'write "material.friction_deg"'),
    ({"kind": "grid", "values": {"shear.normal_stresses": [1e4]}},
     'design.values."shear.normal_stresses"', "single-number"),
    ({"kind": "grid", "values": {"material.friction_deg": []}},
     'design.values."material.friction_deg"', "non-empty array"),
    ({"kind": "grid", "values": {"material.friction_deg": [20, 20]}},
     'design.values."material.friction_deg"', "distinct"),
    ({"kind": "grid", "values": {"material.friction_deg": [20, "30"]}},
     'design.values."material.friction_deg"', "element 1"),
    ({"kind": "lhs", "bounds": {"material.friction_deg": [20, 30]}}, "design.n", "missing"),
    ({"kind": "lhs", "n": 0, "bounds": {"material.friction_deg": [20, 30]}}, "design.n",
     "an integer in [1, 10000], got 0"),
    ({"kind": "lhs", "n": 4, "bounds": {"material.friction_deg": [30, 20]}},
     'design.bounds."material.friction_deg"', "inverted bounds"),
    ({"kind": "lhs", "n": 4, "bounds": {"material.friction_deg": [20]}},
     'design.bounds."material.friction_deg"', "[min, max]"),
    ({"kind": "one_at_a_time", "levels": {"material.cohesion": [1e3],
                                          "material.normal_cohesion": [2e3]}},
     'design.levels."material.cohesion"', "cannot be varied alongside"),
])
def test_design_mistakes_name_the_key(design, key, words):
    err = error(campaign(design))
    assert (err.source, err.key) == ("c.campaign.toml", key)
    assert words in err.message


@pytest.mark.parametrize(("design", "key", "words"), [
    ({"kind": "grid", "values": {"material.friction_deg": [20, 95]}},
     'design.values."material.friction_deg"', "design point 1"),
    ({"kind": "grid", "values": {"particles.count": [TINY_COUNT, 3 * TINY_COUNT]}},
     'design.values."particles.count"', "design point 1 (particles.count = "),
    ({"kind": "grid", "values": {"particles.count": [TINY_COUNT + 0.5]}},
     'design.values."particles.count"', "expected an integer"),
    ({"kind": "grid", "values": {"material.cohesion": [-1]}},
     'design.values."material.cohesion"', "expected a number >= 0"),
    ({"kind": "lhs", "n": 2, "bounds": {"material.friction_deg": [30, 120]}},
     'design.bounds."material.friction_deg"', "max of material.friction_deg"),
    ({"kind": "grid", "values": {"particles.radius": [0.001, 0.004]}},
     'design.values."particles.radius"', "radius too large"),
])
def test_a_point_that_makes_an_invalid_config_is_reported_with_its_key(design, key, words):
    err = error(campaign(design))
    assert err.key == key and words in err.message and "change the design" in err.message


def test_campaign_file_mistakes_name_the_key():
    assert error({"bsae": "tiny.toml"}).message.endswith("did you mean 'base'?")
    assert error({"design": {}}).key == "base"
    missing = error(campaign({}) | {"base": "nope.toml"})
    assert missing.key == "base" and "relative to the campaign file" in missing.message
    inline = tiny_data()
    inline["material"]["friction_deg"] = 120
    assert error({"base": inline, "design": {}}).key == "base.material.friction_deg"
    assert error({"base": "tiny.toml"}).key == "design"


@pytest.mark.parametrize(("executor", "key", "words"), [
    ({"kind": "dusk"}, "executor.kind", "one of 'local', 'dask'"),
    ({"jobz": 2}, "executor.jobz", "did you mean 'jobs'"),
    ({"address": "tcp://x:8786"}, "executor.address", 'only for kind = "dask"'),
    ({"kind": "dask"}, "executor.address", "needs a running scheduler"),
    ({"kind": "dask", "address": "tcp://x:8786", "jobs": 4}, "executor.jobs", "remove jobs"),
    ({"kind": "dask", "address": "tcp://x:8786",
      "jobqueue": {"kind": "slurm", "cores": 4, "memory": "4GB", "walltime": "01:00:00"}},
     "executor.jobqueue", "not both"),
    ({"kind": "dask", "jobqueue": {"kind": "slurm", "cores": 4, "walltime": "01:00:00"}},
     "executor.jobqueue.memory", "missing required key"),
    ({"kind": "dask", "jobqueue": {"kind": "lsf", "cores": 4, "memory": "4GB",
                                   "walltime": "01:00:00"}},
     "executor.jobqueue.kind", "'slurm', 'pbs'"),
    ({"kind": "dask", "jobqueue": {"kind": "slurm", "cores": 4, "memory": "4GB",
                                   "walltime": "one hour"}},
     "executor.jobqueue.walltime", '"HH:MM:SS"'),
    ({"kind": "dask", "jobqueue": {"kind": "slurm", "cores": 4, "memory": "4GB",
                                   "walltime": "01:00:00", "processes": 3}},
     "executor.jobqueue.processes", "divisor of cores"),
    ({"kind": "dask", "jobqueue": {"kind": "slurm", "cores": 4, "memory": "4GB",
                                   "walltime": "01:00:00", "job_script_prologue": "module"}},
     "executor.jobqueue.job_script_prologue", "array of strings"),
])
def test_executor_mistakes_name_the_key(executor, key, words):
    design = {"kind": "grid", "values": {"material.friction_deg": [20]}}
    err = error(campaign(design, executor=executor))
    assert err.key == key and words in err.message


def test_executor_settings_are_read_from_the_campaign_or_else_the_base():
    design = {"kind": "grid", "values": {"material.friction_deg": [20]}}
    assert parse(campaign(design)).executor == ExecutorSection()
    inline = tiny_data() | {"executor": {"kind": "dask", "address": "tcp://10.0.0.1:8786"}}
    assert parse({"base": inline, "design": design}).executor == ExecutorSection(
        kind="dask", address="tcp://10.0.0.1:8786")
    jobqueue = {"kind": "slurm", "queue": "short", "cores": 8, "memory": "16GB",
                "walltime": "02:00:00", "job_script_prologue": ["module load yade"]}
    settings = parse(campaign(design, executor={"kind": "dask", "jobs": 16,
                                                "jobqueue": jobqueue})).executor
    assert settings.jobs == 16
    assert settings.jobqueue == JobqueueSection(
        kind="slurm", cores=8, memory="16GB", walltime="02:00:00", queue="short",
        job_script_prologue=("module load yade",))
    assert settings.jobqueue.workers_per_job == 8


def test_shipped_campaigns_expand():
    sensitivity = load_campaign(CAMPAIGNS / "sensitivity.campaign.toml")
    assert len(sensitivity.points) == 1 + 2 + 2 + 2
    cohesive = sensitivity.configs[3]
    assert cohesive.material.normal_cohesion == cohesive.material.shear_cohesion > 0
    grid = load_campaign(CAMPAIGNS / "grid.campaign.toml")
    assert len(grid.points) == 4
    assert {c.material.friction_deg for c in grid.configs} == {20.0, 30.0}


def test_points_that_share_a_packing_are_planned_round_robin_over_samples():
    """Cohesion does not change the prepared sample: two points share three samples."""
    base = tiny_data()
    base["shear"] |= {"normal_stresses": [1e4, 2e4], "repeats": 3}
    loaded = parse({"base": base, "design": {"kind": "grid",
                                             "values": {"material.cohesion": [0, 1e3]}}})
    planned = plan(loaded, ENGINE)
    assert len(planned) == 2 * 2 * 3 and len({p.key for p in planned}) == 12
    order = list(unique_tests(planned).values())
    assert [t.seed for t in order[:3]] == [1, 2, 3]  # different samples first
    assert [t.seed for t in order] == [1, 2, 3] * 4


def test_points_whose_tests_all_failed_keep_their_row_with_the_reason(tmp_path):
    loaded = load_campaign(CAMPAIGNS / "sensitivity.campaign.toml")
    failed = runner.TestRecord({"status": "timeout", "normal_stress_pa": 1e4, "seed": 1}, tmp_path,
                        reused=False)
    run = CampaignRun([fit_records([failed, failed]) for _ in loaded.points], [failed])
    table = points_table(loaded, run)
    assert list(table["point"]) == list(range(7))
    assert table["peak_phi_deg"].isna().all() and (table["n_failed"] == 2).all()
    assert table["fit_error"].str.contains("2 failed").all()
    assert (table["moved"] == ["", "material.friction_deg", "material.friction_deg",
                               "material.cohesion", "material.cohesion",
                               "material.rolling_eta", "material.rolling_eta"]).all()


def _synthetic_points() -> pd.DataFrame:
    rows = []
    for index, (friction, eta) in enumerate([(20, 0), (20, 0.2), (30, 0), (30, 0.2)]):
        row = {"point": index, "material.friction_deg": friction, "material.rolling_eta": eta}
        for strength, shift in (("peak", 2.0), ("residual", 0.0)):
            phi, c = 15 + 0.5 * friction + 20 * eta + shift, 300 + 1000 * eta
            row |= {f"{strength}_phi_deg": phi, f"{strength}_phi_ci_low_deg": phi - 1,
                    f"{strength}_phi_ci_high_deg": phi + 1, f"{strength}_c_pa": c,
                    f"{strength}_c_ci_low_pa": c - 100, f"{strength}_c_ci_high_pa": c + 100}
        rows.append(row)
    rows[3]["residual_phi_deg"] = np.nan  # a point without a fit
    return pd.DataFrame(rows)


def test_parameter_plots_and_maps_render(tmp_path):
    points = _synthetic_points()
    parameters = ("material.friction_deg", "material.rolling_eta")
    plot_parameters(points, parameters, tmp_path / "grid.png")
    base = {"material.friction_deg": 20, "material.rolling_eta": 0}
    plot_parameters(points.iloc[:3], parameters, tmp_path / "oat.png", base=base)
    plot_maps(points, *parameters, tmp_path / "maps.png")
    for name in ("grid.png", "oat.png", "maps.png"):
        assert (tmp_path / name).stat().st_size > 10_000


def _result(path: Path, status: str, message: str = "") -> None:
    path.mkdir(parents=True)
    write_json_atomic(path / "result.json", {"status": status, "failure_message": message,
                                             "normal_stress_pa": 1e4, "seed": 1})


def test_status_tells_finished_failed_running_interrupted_and_pending(tmp_path):
    tests = tmp_path / "runs" / "tests"
    _result(tests / "aok", "ok")
    _result(tests / "bfail", "servo_lost", "normal stress off by 9%")
    (tests / "crun").mkdir()
    (tests / "dgone").mkdir()
    keys = ["aok", "bfail", "crun", "dgone", "epend"]
    write_json_atomic(tmp_path / "campaign.json", {"points": [{"point": 0, "values": {}, "tests": [
        {"key": key, "normal_stress_pa": 1e4 * (i + 1), "seed": 1} for i, key in enumerate(keys)
    ]}]})
    lock = tmp_path / "runs" / "locks" / "tests-crun.lock"
    with file_lock(lock):
        shown = CliRunner().invoke(main, ["status", str(tmp_path)])
    assert shown.exit_code == 0, shown.output
    assert "5 tests in the campaign plan" in shown.output
    assert ("finished 2 (1 ok, 1 failed), running 1, pending 2 (1 interrupted, will run again)"
            in shown.output)
    assert "point 0, sigma 20000 Pa, seed 1: servo_lost: normal stress off by 9%" in shown.output
    (tmp_path / "campaign.json").unlink()
    alone = CliRunner().invoke(main, ["status", str(tmp_path)])
    assert "4 tests in the store (no campaign plan)" in alone.output
    assert "running 0, pending 2 (2 interrupted" in alone.output


def test_status_of_a_directory_without_a_store_fails_with_status_2(tmp_path):
    shown = CliRunner().invoke(main, ["status", str(tmp_path)])
    assert shown.exit_code == 2 and "no run store" in shown.output


def test_status_counts_the_worker_jobs_a_stand_in_squeue_lists(tmp_path, monkeypatch):
    """A stand-in squeue (a test double of Slurm's, named as such) lists the jobs by name;
    the real one is in tests/test_slurm.py."""
    (tmp_path / "runs" / "tests").mkdir(parents=True)
    write_json_atomic(tmp_path / "worker-jobs.json", {"kind": "slurm", "job_name": "yadecal-x"})
    stand_in_command(tmp_path, "squeue", '[ "$2" = "-n" ] && [ "$3" = "yadecal-x" ] || exit 1\n'
                     'printf "41 RUNNING\\n42 PENDING\\n43 PENDING\\n"\n', monkeypatch)
    shown = CliRunner().invoke(main, ["status", str(tmp_path)])
    assert shown.exit_code == 0, shown.output
    assert "worker jobs (slurm, named yadecal-x): 1 running, 2 queued (41, 42, 43)" in shown.output
    monkeypatch.setenv("PATH", str(tmp_path / "nothing"))
    away = CliRunner().invoke(main, ["status", str(tmp_path)])
    assert "squeue is not on PATH here; run yadecal status on the cluster's login node" in (
        away.output)
