"""`yadecal campaign`: every point of a design of experiments, each a whole failure line."""

from __future__ import annotations

from pathlib import Path

import click

from yadecal.campaign.plan import PLAN_FILE, census, plan, write_plan, write_scripts
from yadecal.campaign.run import run_campaign, write_outputs
from yadecal.campaign.spec import Campaign, describe, load_campaign
from yadecal.cli.common import (
    InputError,
    check_engine,
    check_executor,
    check_regular_file,
    executor_settings,
    jobs_option,
    out_option,
    output_directory,
    run_on,
)
from yadecal.config import ConfigError
from yadecal.sim.dask_executor import BackendError, JobSetup, check_backend, job_script
from yadecal.sim.engine import find_engine
from yadecal.sim.progress import Progress
from yadecal.sim.store import RunStore


@click.command()
@click.argument("file", type=click.Path(dir_okay=False, path_type=Path),
                callback=check_regular_file)
@out_option("yadecal-campaign")
@jobs_option
@click.option("--dry-run", is_flag=True,
              help="Validate every point, count the tests, write each test's YADE script "
                   "to DIR/dry-run/<point>/ (as `yadecal render` prints it, preparing its "
                   "own sample) and, with [executor.jobqueue], the batch job script; run "
                   "nothing.")
def campaign(file: Path, out: Path, jobs, dry_run: bool):
    """Run the campaign FILE: a base config and a [design] of parameter values.

    Each design point is a whole failure line of the base (every normal stress x every
    repeat, the same seeds at every point). All tests of all points run as one batch on
    the [executor] of FILE (local pool or Dask). DIR gets points.csv (phi and c per
    point), tests.csv, parameters.png, maps.png (two-parameter grids) and campaign.json
    (the plan `yadecal status DIR` reads). Finished tests are kept in DIR/runs: run the
    command again to resume.
    """
    try:
        loaded = load_campaign(file)
    except ConfigError as err:
        raise InputError(str(err)) from None
    settings = executor_settings(loaded.executor, jobs, str(file))
    check_engine(loaded.base)
    engine = find_engine(loaded.base.yade.executable)
    batch_script = _batch_script(loaded, settings, out) if dry_run else None
    if not dry_run:
        check_executor(settings, str(file))
    with output_directory(out):
        store = RunStore(out / "runs")
        planned = plan(loaded, engine)
        count = census(loaded, planned, store)
        click.echo(f"{count.n_points} design points, {count.n_tests} YADE tests, "
                   f"{count.n_finished} already in the store")
        if dry_run:
            _dry_run(planned, out, batch_script)
            return
        write_plan(out / PLAN_FILE, loaded, planned)
        name = file.name.removesuffix(".toml").removesuffix(".campaign")
        progress = Progress(count.n_tests, f"campaign {name}")
        try:
            with run_on(settings, str(file), loaded.base, out) as executor:
                run = run_campaign(loaded, planned, store, executor, progress)
        finally:
            progress.close()
        points = write_outputs(loaded, run, out)
    click.echo(f"{len(run.records)} tests: {run.n_run} run, {run.n_reused} reused, "
               f"{run.n_failed} failed")
    for index, (point, line) in enumerate(zip(loaded.points, run.lines, strict=True)):
        row = points.iloc[index]
        fits = "; ".join(
            f"{strength} phi = {row[f'{strength}_phi_deg']:.2f} deg, "
            f"c = {row[f'{strength}_c_pa']:.0f} Pa"
            for strength in line.fits
        )
        click.echo(f"point {index} ({describe(point)}): "
                   + (fits or f"no fit: {row['fit_error']}"))
    click.echo(f"results in {out}")
    if not any(line.fits for line in run.lines):
        raise click.ClickException("no failure line could be fitted at any point")


def _batch_script(loaded: Campaign, settings, out: Path) -> str | None:
    """The batch job script a dry run writes, built before anything is written: building it
    is dask-jobqueue's own check of the [executor.jobqueue] values."""
    if settings.jobqueue is None:
        return None
    try:
        check_backend(settings)
    except BackendError as err:  # a dry run is for review, often away from the cluster
        click.echo(f"warning: {loaded.source}: {err}", err=True)
    try:
        setup = JobSetup(loaded.base.yade.executable, out.absolute())
        return job_script(settings.jobqueue, setup=setup)
    except BackendError as err:
        raise InputError(f"{loaded.source}: {err}") from None
    except (TypeError, ValueError) as err:
        raise InputError(f"{loaded.source}: executor.jobqueue: dask-jobqueue cannot write a "
                         f"job script from these values: {err}") from None


def _dry_run(planned, out: Path, batch_script: str | None) -> None:
    directory = out / "dry-run"
    scripts = write_scripts(planned, directory)
    click.echo(f"{len(scripts)} scripts in {directory}")
    if batch_script is not None:
        (directory / "job_script.sh").write_text(batch_script)
        click.echo(f"batch job script in {directory / 'job_script.sh'}")
    click.echo("dry run: nothing ran")
