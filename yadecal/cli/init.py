"""`yadecal init`: write a commented config.toml from a lab sheet; runs no YADE."""

from __future__ import annotations

import math
import os
from pathlib import Path

import click

from yadecal.calibration.init.init_config import Request, initialise
from yadecal.calibration.init.init_lab import InitError
from yadecal.calibration.init.init_scene import FIRST_LOOK
from yadecal.cli.common import InputError
from yadecal.config import MAX_JOBS, printable

_SIZES = ("length", "width", "diameter", "inner_diameter", "outer_diameter", "height",
          "lower_height")


def _positive(ctx, param, value: float | None) -> float | None:
    if value is not None and not (math.isfinite(value) and value > 0):
        raise click.BadParameter(f"expected a finite number > 0, got {value}", ctx, param)
    return value


def _size(ctx, param, value: float | None) -> float | None:
    """A cell's size in m, within the config's own limits (1 um to 10 m)."""
    if value is not None and not (math.isfinite(value) and 1e-6 <= value <= 10):
        raise click.BadParameter(f"expected a size in m from 1e-06 to 10, got {value}", ctx,
                                 param)
    return value


_HELP = {"inner_diameter": "The lab annulus's inner wall: its diameter, m (--cell annular).",
         "outer_diameter": "The lab annulus's outer wall: its diameter, m (--cell annular).",
         "height": "The lab cell's inner height, m (an annulus: its sample, floor to lid)."}


def _size_option(name: str):
    default = f"The lab cell's inner {name.replace('_', ' ')}, m."
    return click.option(f"--{name.replace('_', '-')}", name, type=float, callback=_size,
                        metavar="M", help=_HELP.get(name, default))


def _options(function):
    for name in reversed(_SIZES):
        function = _size_option(name)(function)
    return function


@click.command()
@click.option("--lab", type=click.Path(path_type=Path), required=True,
              help="The lab file: a CSV of shear tests, of whole curves, or a Jenike sheet "
                   "(docs/lab-target.md); its kind is read from its header.")
@click.option("--sieve", type=click.Path(path_type=Path), default=None,
              help="The lab's sieve table, CSV size_m,passing (docs/psd.md); without it the "
                   "spheres' size is free.")
@click.option("--cell", "shape", type=click.Choice(("rectangular", "circular", "annular")),
              default="rectangular", show_default=True,
              help="The shear cell's kind: a split box, a circular (Jenike) cell, or a ring "
                   "shear tester's annulus.")
@_options
@click.option("--particles", type=click.IntRange(1, 10**7), default=2000, show_default=True,
              help="The most spheres per test: the budget that sets the size scale.")
@click.option("--cores", type=click.IntRange(1, MAX_JOBS), default=os.cpu_count() or 1,
              show_default="this machine's", help="Cores the cost is estimated on "
              "(executor.jobs).")
@click.option("--hours", type=float, callback=_positive, default=None,
              help="Hours the calibration may take: beyond them, what to trade and by how much.")
@click.option("--particle-density", "density", type=float, callback=_positive, default=2600.0,
              show_default=True, help="Density of the particles' solid, kg/m3.")
@click.option("--output", type=click.Path(path_type=Path), default=Path("config.toml"),
              show_default=True, help="The config to write.")
@click.option("--force", is_flag=True, help="Overwrite an existing --output.")
@click.option("--first-look", is_flag=True,
              help="Where --particles cannot fill a cell of ASTM D3080's proportions, write a "
                   f"smaller scene (down to {FIRST_LOOK.across:g} largest diameters across, "
                   f"{FIRST_LOOK.high:g} high) for a first look at the noise, the cost and the "
                   "reach; the file says it is no calibration of a material.")
def init(lab, sieve, shape, particles, cores, hours, density, output, force, first_look,
         **cell):
    """Write a commented config.toml for calibrating against the lab file --lab.

    Every value carries a comment saying why it was chosen and by which rule: the normal
    stresses and repeats of the sheet; the lab's cell (--length --width --height, or
    --diameter --height [--lower-height] with --cell circular, or --inner-diameter
    --outer-diameter --height with --cell annular), or else the smallest of ASTM D3080's
    proportions (an annulus: across its width, round a narrow core); the size scale at which
    --particles fills it; a velocity within the quasi-static bound; the parameters the
    target needs (friction; cohesion when the lab's c is above its error; rolling resistance
    when its phi is beyond smooth spheres); a Jenike sheet's procedure (on the annular cell,
    the ring shear tester's, ASTM D6773). It
    prints the estimated cost, and with --hours what to trade. With --first-look a budget
    below ASTM's proportions gives a smaller scene, said so in the file. Then run
    `yadecal calibrate --plan OUTPUT`. See docs/init.md.
    """
    if output.exists() and not force:
        raise InputError(printable(f"--output: {output} exists: give another path, or --force "
                                   "to overwrite it"))
    if output.is_dir():
        raise InputError(printable(f"--output: {output} is a directory: give a file's path"))
    if not output.resolve().parent.is_dir():
        raise InputError(printable(f"--output: {output.parent} is not a directory: create it "
                                   "or write elsewhere"))
    sizes = {name: value for name, value in cell.items() if value is not None}
    request = Request(lab, sieve, shape, sizes, particles, cores, hours, output, density,
                      first_look)
    try:
        written = initialise(request)
    except InitError as err:
        raise InputError(printable(str(err))) from None
    output.write_text(written.text, encoding="utf-8")
    for line in written.messages:
        click.echo(line)
    click.echo(f"wrote {printable(str(output))}; next: yadecal calibrate --plan "
               f"{printable(str(output))} --out DIR")
