"""`yadecal sensitivity`: which micro-parameter moves which measured value, before a
calibration spends its tests."""

from __future__ import annotations

from pathlib import Path

import click

from yadecal.calibration.run import bound_lines_cost, run_pilot, run_sensitivity
from yadecal.cli.common import calibration_session, config_argument, jobs_option, out_option
from yadecal.config import astm_warning


@click.command()
@config_argument
@out_option("yadecal-calibration")
@jobs_option
def sensitivity(config: Path, out: Path, jobs):
    """Measure the effect of every [calibration.parameters] entry of CONFIG on every value
    its tests give: peak phi and c, the residual ones when the tests run past the peak,
    and the bulk density after consolidation.

    Two lines of new seeds at the start point, then one line at each bound of each
    parameter (the others at their start). An effect is the change from the lower bound to
    the upper, with a standard error from the noise of every test pooled, and as a multiple
    of the target's tolerance. The table ends with which parameters to calibrate, which to
    leave fixed (they move nothing measurable) and which pairs trade off.

    Writes DIR/sensitivity.json and DIR/sensitivity.png. Its lines are journaled like a
    calibration's: `yadecal calibrate --plan` or `calibrate` into the same DIR reuses them.
    Exit status: 0 done, 1 error, 2 bad input.
    """
    with calibration_session(config, jobs, out) as (resolved, executor):
        loaded = resolved.config
        warning = astm_warning(loaded)
        if warning:
            click.echo(warning, err=True)
        pilot = run_pilot(loaded, out, executor, executor.jobs, _log)
        click.echo(f"sensitivity: {bound_lines_cost(loaded, pilot)}")
        result = run_sensitivity(loaded, out, executor, _log)
    for line in result.describe():
        click.echo(line)
    click.echo(f"results in {out}")


def _log(message: str) -> None:
    click.echo(message, err=True)
