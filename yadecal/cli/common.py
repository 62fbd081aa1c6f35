"""What every subcommand shares: loading a config, its executor, the output directory and
its lock."""

from __future__ import annotations

import math
import os
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import replace
from pathlib import Path

import click

from yadecal.calibration.lab_target import ResolvedTarget, resolve_target
from yadecal.config import MAX_JOBS, MAX_SEED, Config, ConfigError, ExecutorSection, load_config
from yadecal.sim.dask_executor import BackendError, make_executor
from yadecal.sim.engine import EngineError, find_engine
from yadecal.sim.executors import Executor
from yadecal.sim.store import file_lock


class InputError(click.ClickException):
    """A mistake in the input: one line, exit status 2, nothing written."""

    exit_code = 2


_NAME_MAX = 255  # bytes of one path component on Linux file systems
_PATH_MAX = 4095  # bytes of a whole path the kernel accepts


def check_path(ctx, param, value: Path) -> Path:
    """A name the file system refuses is a mistake in the input, caught before anything."""
    path = os.fsencode(value)
    longest = max(map(len, path.split(b"/")))
    if len(path) > _PATH_MAX or longest > _NAME_MAX:
        raise click.BadParameter(
            f"expected a path of at most {_PATH_MAX} bytes with names of at most {_NAME_MAX} "
            f"between slashes, got {len(path)} bytes, the longest name {longest}", ctx, param)
    return value


def _check_finite(ctx, param, value: float | None) -> float | None:
    if value is not None and not math.isfinite(value):
        raise click.BadParameter(f"expected a finite number, got {value}", ctx, param)
    return value


def config_argument(function):
    return click.argument("config", type=click.Path(dir_okay=False, path_type=Path))(function)


def out_option(default: str):
    return click.option(
        "--out", "out", type=click.Path(file_okay=False, path_type=Path), default=default,
        show_default=True, callback=check_path,
        help="Output directory (created; holds the run store too).",
    )


def jobs_option(function):
    return click.option(
        "--jobs", "-j", type=click.IntRange(1, MAX_JOBS), default=None,
        help="Concurrent YADE processes [default: [executor] jobs, else the number of cores].",
    )(function)


def normal_stress_option(required: bool, help: str):
    return click.option(
        # No default=None: since click 8.3 an explicit None satisfies required=True.
        "--normal-stress", type=click.FloatRange(min=0, min_open=True), required=required,
        callback=_check_finite, help=help,
    )


def seed_option(function):
    return click.option(
        "--seed", type=click.IntRange(0, MAX_SEED), default=None,
        help="Packing seed of the single test [default: shear.seed].",
    )(function)


def read_config(path: Path) -> Config:
    """The config with its [target] as used (a lab file's values typed in)."""
    return read_target(path).config


def read_target(path: Path) -> ResolvedTarget:
    """The config and where its target came from; a mistake in a lab file, too, is one line."""
    try:
        return resolve_target(load_config(path))
    except ConfigError as err:
        raise InputError(str(err)) from None


def executor_settings(settings: ExecutorSection, jobs: int | None, source: str
                      ) -> ExecutorSection:
    """The [executor] of the file `source`, with --jobs (if given) in place of its jobs."""
    if jobs is None:
        return settings
    if settings.address is not None:
        raise InputError(f"--jobs: the workers of the Dask scheduler at {settings.address} "
                         f"(executor.address in {source}) decide how many tests run; "
                         f"drop --jobs")
    return replace(settings, jobs=jobs)


@contextmanager
def run_on(settings: ExecutorSection, source: str) -> Iterator[Executor]:
    """The executor of the settings (local pool or Dask), closed on exit; a Dask backend that
    is missing or unreachable is one line naming the file."""
    try:
        with make_executor(settings) as executor:
            yield executor
    except BackendError as err:
        raise click.ClickException(f"{source}: {err}") from None


def check_engine(config: Config) -> None:
    try:
        find_engine(config.yade.executable)
    except EngineError as err:
        raise click.ClickException(str(err)) from None


@contextmanager
def output_directory(out: Path) -> Iterator[Path]:
    """Create the directory and hold its lock: a second yadecal on it stops with a message."""
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as err:
        raise click.ClickException(f"cannot create output directory {out}: {err}") from None
    if not os.access(out, os.W_OK):
        raise click.ClickException(f"output directory {out} is not writable")
    with file_lock(out / ".yadecal.lock", blocking=False) as acquired:
        if not acquired:
            raise click.ClickException(
                f"another yadecal process is using {out}; wait for it or choose another --out"
            )
        yield out
