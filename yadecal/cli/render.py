"""`yadecal render`: print the YADE script of one test; runs nothing."""

from pathlib import Path

import click

from yadecal.cli.common import (
    check_normal_stress,
    config_argument,
    normal_stress_option,
    read_config,
    seed_option,
)
from yadecal.sim.scripts import render_shear_script


@click.command()
@config_argument
@normal_stress_option(True, "Normal stress held by the lid, Pa.")
@seed_option
def render(config: Path, normal_stress: float, seed: int | None):
    """Print the YADE script of one shear test of CONFIG (it prepares its own sample)."""
    loaded = read_config(config)
    check_normal_stress(loaded, normal_stress)
    seed = loaded.shear.seed if seed is None else seed
    click.echo(render_shear_script(loaded, normal_stress, seed), nl=False)
