"""`yadecal status`: what a campaign or calibration directory has done, read from its store,
and the batch jobs its workers run in, asked of the queue.

It only reads (and tries test locks without waiting), so it is safe while a command runs.
A test is running when its lock in DIR/runs/locks is held: the lock dies with its process,
so a directory without result.json whose lock is free was left by an interrupted run.
"""

from __future__ import annotations

import json
import shutil
import subprocess
from collections import Counter
from dataclasses import dataclass
from pathlib import Path

import click

from yadecal.campaign.run import PLAN_FILE
from yadecal.cli.common import InputError, check_path
from yadecal.sim.dask_executor import JOBS_FILE
from yadecal.sim.store import RunStore, StoreKind, file_lock
from yadecal.sim.test_result import TestResult

QUEUE_TIMEOUT_S = 30.0


@dataclass(frozen=True)
class TestState:
    key: str
    state: str  # ok | failed | running | interrupted | pending
    label: str
    result: TestResult | None


def _planned(directory: Path) -> dict[str, str] | None:
    """Test key -> label from the campaign plan, or None when there is none."""
    path = directory / PLAN_FILE
    if not path.exists():
        return None
    try:
        plan = json.loads(path.read_text())
        return {
            test["key"]: f"point {point['point']}, sigma {test['normal_stress_pa']:g} Pa, "
                         f"seed {test['seed']}"
            for point in plan["points"]
            for test in point["tests"]
        }
    except (OSError, ValueError, KeyError, TypeError) as err:
        raise click.ClickException(f"{path}: unreadable plan ({err}); run the campaign "
                                   f"command again to rewrite it") from None


def _held(lock: Path) -> bool:
    if not lock.exists():  # never claimed; do not create lock files in someone's store
        return False
    with file_lock(lock, blocking=False) as acquired:
        return not acquired


def survey(directory: Path) -> tuple[list[TestState], bool]:
    """Every known test's state, and whether a campaign plan listed them."""
    store = RunStore(directory / "runs")
    planned = _planned(directory)
    keys = dict.fromkeys(planned or {})
    tests = StoreKind.TESTS
    keys |= dict.fromkeys(sorted(p.name for p in (store.root / tests).glob("*") if p.is_dir()))
    keys |= dict.fromkeys(sorted(p.name.removeprefix(f"{tests}-").removesuffix(".lock")
                                 for p in (store.root / "locks").glob(f"{tests}-*.lock")))
    states = []
    for key in keys:
        result = store.finished_test(key)
        if result is not None:
            state = "ok" if result.ok else "failed"
        elif _held(store.root / "locks" / f"{tests}-{key}.lock"):
            state = "running"
        elif store.directory(StoreKind.TESTS, key).exists() or planned is None:
            state = "interrupted"
        else:
            state = "pending"
        label = (planned or {}).get(key) or (
            f"sigma {result.normal_stress_pa:g} Pa, seed {result.seed}"
            if result and result.normal_stress_pa is not None else "")
        states.append(TestState(key, state, label, result))
    return states, planned is not None


def worker_jobs(directory: Path) -> str | None:
    """One line on the batch jobs of the command that ran on a job queue in DIRECTORY
    (queued and running, by their job name), or None when it ran elsewhere."""
    path = directory / JOBS_FILE
    if not path.exists():
        return None
    try:
        jobs = json.loads(path.read_text())
        kind, name = jobs["kind"], jobs["job_name"]
    except (OSError, ValueError, KeyError, TypeError) as err:
        return f"worker jobs: {path} is unreadable ({err})"
    command = {"slurm": ["squeue", "-h", "-n", name, "-o", "%i %T"],
               "pbs": ["qstat", "-f", "-F", "json"]}[kind]
    if shutil.which(command[0]) is None:
        return (f"worker jobs ({kind}, named {name}): {command[0]} is not on PATH here; run "
                "yadecal status on the cluster's login node")
    try:
        listing = subprocess.run(command, capture_output=True, text=True, check=True,
                                 timeout=QUEUE_TIMEOUT_S).stdout
    except (OSError, subprocess.SubprocessError) as err:
        return f"worker jobs ({kind}, named {name}): {command[0]} failed ({err})"
    try:
        states = _slurm_states(listing) if kind == "slurm" else _pbs_states(listing, name)
    except (ValueError, AttributeError) as err:  # a qstat without JSON output (not PBS Pro)
        return f"worker jobs ({kind}, named {name}): cannot read {command[0]}'s output ({err})"
    counts = Counter(states.values())
    return (f"worker jobs ({kind}, named {name}): {counts['running']} running, "
            f"{counts['queued']} queued" + (f" ({', '.join(sorted(states))})" if states else ""))


_SLURM_QUEUED = {"PENDING", "CONFIGURING", "REQUEUED", "RESIZING", "SUSPENDED"}


def _slurm_states(listing: str) -> dict[str, str]:
    states = {}
    for row in listing.splitlines():
        job, _, state = row.partition(" ")
        if state in _SLURM_QUEUED:
            states[job] = "queued"
        elif state in ("RUNNING", "COMPLETING"):
            states[job] = "running"
    return states


def _pbs_states(listing: str, name: str) -> dict[str, str]:
    jobs = json.loads(listing or "{}").get("Jobs", {})
    by_letter = {"Q": "queued", "H": "queued", "W": "queued", "R": "running", "E": "running"}
    return {job: by_letter[info.get("job_state")] for job, info in jobs.items()
            if info.get("Job_Name") == name and info.get("job_state") in by_letter}


@click.command()
@click.argument("directory", type=click.Path(file_okay=False),
                callback=check_path)
def status(directory: Path):
    """Count the finished, failed, running and pending tests of DIRECTORY.

    DIRECTORY is the --out of `yadecal campaign`, `calibrate` or `shear`. Pending tests
    are known only for a campaign (from its campaign.json plan); elsewhere only tests that
    were started are seen. Failed tests are listed with their status and message. A
    command that ran on Slurm or PBS also has its worker jobs counted, queued and running
    (asked of squeue or qstat, so run it where those work).
    """
    if not (directory / "runs").is_dir():
        raise InputError(f"{directory}: no run store {directory / 'runs'}; expected the --out "
                         f"directory of yadecal campaign, calibrate or shear")
    states, planned = survey(directory)
    counts = Counter(state.state for state in states)
    finished = counts["ok"] + counts["failed"]
    pending = counts["pending"] + counts["interrupted"]
    click.echo(f"{directory}: {len(states)} tests "
               + ("in the campaign plan" if planned else "in the store (no campaign plan)"))
    click.echo(f"finished {finished} ({counts['ok']} ok, {counts['failed']} failed), "
               f"running {counts['running']}, pending {pending}"
               + (f" ({counts['interrupted']} interrupted, will run again)"
                  if counts["interrupted"] else ""))
    jobs = worker_jobs(directory)
    if jobs:
        click.echo(jobs)
    failed = [state for state in states if state.state == "failed"]
    if failed:
        click.echo("failed tests:")
    for state in failed:
        result = state.result
        click.echo(f"  {state.label or state.key}: {result.status}: "
                   f"{result.failure_message or ''} [runs/{StoreKind.TESTS}/{state.key}]")
