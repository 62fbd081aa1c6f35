"""`yadecal calibrate`: from a start point to micro-parameters that hit the target phi and c."""

from __future__ import annotations

import sys
from pathlib import Path

import click

from yadecal.calibrate import CalibrationError, Outcome
from yadecal.calibration_run import run_calibration
from yadecal.cli.common import (
    InputError,
    check_engine,
    config_argument,
    jobs_option,
    out_option,
    output_directory,
    read_config,
)
from yadecal.executors import LocalExecutor
from yadecal.journal import JournalMismatch


@click.command()
@config_argument
@out_option("yadecal-calibration")
@jobs_option
def calibrate(config: Path, out: Path, jobs):
    """Calibrate the [calibration.parameters] of CONFIG until its failure line hits [target].

    The start point's failure line first; then a sensitivity study (one point per
    parameter, perturbed toward the target, same seeds) gives the Jacobian of (phi, c) and
    the best point so far; bounded, damped Gauss-Newton steps with Broyden updates follow.
    Every failure line is journaled in DIR/journal.jsonl and every test kept in DIR/runs:
    the same command after a crash or Ctrl-C continues where it stopped. A DIR whose journal
    was made by another config (other than executor, yade.threads, yade.timeout_s or
    calibration.max_simulations) is refused with exit status 2.

    Exit status: 0 converged, 3 stopped at the noise floor of the failure line,
    4 budget (calibration.max_simulations) spent, 5 blocked by a bound; 1 error, 2 bad input.
    """
    loaded = read_config(config)
    if loaded.calibration is None:
        raise InputError(
            f"{config}: calibration: missing section; add [calibration] with "
            "[calibration.parameters.NAME] start/min/max"
        )
    check_engine(loaded)
    with output_directory(out):
        executor = LocalExecutor(jobs or loaded.executor.jobs)
        try:
            outcome, failures = run_calibration(
                loaded, out, executor, lambda s: click.echo(s, err=True)
            )
        except CalibrationError as err:
            raise click.ClickException(str(err)) from None
        except JournalMismatch as err:
            journal = out / "journal.jsonl"
            raise InputError(f"{err}; use another --out or delete {journal}") from None
        _summary(outcome, out)
        if failures:
            kinds = ", ".join(f"{n} {kind}" for kind, n in failures.most_common())
            click.echo(f"failed shear tests (left out of their lines): {kinds}; see {out}/runs")
    sys.exit(outcome.exit_code)


def _summary(outcome: Outcome, out: Path) -> None:
    click.echo(f"status: {outcome.status.name} (exit {outcome.exit_code})")
    click.echo("Jacobian d(macro)/d(parameter):")
    names = outcome.jacobian_columns
    click.echo("  " + " " * 10 + "".join(f"{name:>20}" for name in names))
    for row, values in zip(outcome.jacobian_rows, outcome.jacobian, strict=True):
        click.echo(f"  {row:<10}" + "".join(f"{value:>20.4g}" for value in values))
    for name in outcome.no_effect:
        click.echo(f"  {name}: no measurable effect")
    click.echo("parameters:")
    for name, value in outcome.parameters.items():
        click.echo(f"  {name} = {value:.6g} +/- {outcome.parameter_se[name]:.2g}")
    click.echo(
        f"phi = {outcome.phi_deg:.2f} +/- {outcome.phi_se_deg:.2f} deg, "
        f"c = {outcome.c_pa:.0f} +/- {outcome.c_se_pa:.0f} Pa, "
        f"{outcome.n_simulations} shear tests"
    )
    click.echo(f"results in {out}")
