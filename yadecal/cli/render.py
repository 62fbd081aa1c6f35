"""`yadecal render`: print the YADE script of one test; runs nothing."""

from pathlib import Path

import click

from yadecal.cli.common import config_argument, read_config
from yadecal.scripts import render_shear_script


@click.command()
@config_argument
@click.option("--normal-stress", type=click.FloatRange(min=0, min_open=True), required=True,
              help="Normal stress held by the lid, Pa.")
@click.option("--seed", type=click.IntRange(min=0), default=None,
              help="Packing seed [default: shear.seed].")
def render(config: Path, normal_stress: float, seed: int | None):
    """Print the YADE script of one shear test of CONFIG (it prepares its own sample)."""
    loaded = read_config(config)
    seed = loaded.shear.seed if seed is None else seed
    click.echo(render_shear_script(loaded, normal_stress, seed), nl=False)
