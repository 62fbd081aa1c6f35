"""A Campaign's tests: every point's failure line as store-keyed tests, planned, not run.

`plan` renders every test of every point and hashes its run-store key; `unique_tests` keeps
one test per key (points may share tests) in an order that starts different samples side by
side; `census` counts what the store already holds. `write_plan` writes campaign.json, which
`yadecal status` reads to tell pending tests, and `write_scripts` each test's YADE script for
a dry run. Nothing here runs YADE.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass
from pathlib import Path

from yadecal.campaign.spec import Campaign
from yadecal.line.failure_line import design
from yadecal.sim.engine import YadeEngine
from yadecal.sim.runner import ShearTest, sample_script, test_key
from yadecal.sim.scripts import render_shear_script
from yadecal.sim.store import RunStore, write_json_atomic

PLAN_FILE = "campaign.json"


@dataclass(frozen=True)
class PlannedTest:
    point: int
    test: ShearTest
    key: str  # run-store key


def point_name(index: int) -> str:
    return f"p{index:03d}"


def plan(campaign: Campaign, engine: YadeEngine) -> list[PlannedTest]:
    """Every test of every point with its store key; renders scripts, runs nothing."""
    return [
        PlannedTest(index, test, test_key(test, engine))
        for index, config in enumerate(campaign.configs)
        for test in design(config)
    ]


def unique_tests(planned: list[PlannedTest]) -> dict[str, ShearTest]:
    """One test per store key (points may share tests), in batch order: round robin over
    the shared samples, so the first tests of the pool prepare different samples side by
    side instead of waiting on one."""
    groups: dict[str, list[tuple[str, ShearTest]]] = {}
    seen: set[str] = set()
    for item in planned:
        if item.key not in seen:
            seen.add(item.key)
            groups.setdefault(sample_script(item.test), []).append((item.key, item.test))
    rounds = itertools.zip_longest(*groups.values())
    return dict(pair for round_ in rounds for pair in round_ if pair is not None)


@dataclass(frozen=True)
class Census:
    n_points: int
    n_tests: int  # distinct YADE tests
    n_finished: int  # of those, already in the store (ok or failed)


def census(campaign: Campaign, planned: list[PlannedTest], store: RunStore) -> Census:
    keys = {item.key for item in planned}
    finished = sum(store.finished_test(key) is not None for key in keys)
    return Census(len(campaign.points), len(keys), finished)


def write_plan(path: Path, campaign: Campaign, planned: list[PlannedTest]) -> None:
    """The points and their test keys, for `yadecal status` to tell pending tests."""
    points = [
        {"point": index, "values": point, "tests": [
            {"key": item.key, "normal_stress_pa": item.test.normal_stress,
             "seed": item.test.seed}
            for item in planned if item.point == index
        ]}
        for index, point in enumerate(campaign.points)
    ]
    write_json_atomic(path, {"campaign": campaign.source, "design": campaign.design.kind,
                             "parameters": list(campaign.parameters), "points": points})


def write_scripts(planned: list[PlannedTest], directory: Path) -> list[Path]:
    """Each test's script as `yadecal render` prints it (preparing its own sample)."""
    paths = []
    for item in planned:
        test = item.test
        path = (directory / point_name(item.point)
                / f"sigma{test.normal_stress:g}Pa-seed{test.seed}.py")
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(render_shear_script(test.config, test.normal_stress, test.seed))
        paths.append(path)
    return paths
