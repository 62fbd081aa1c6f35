"""Shared fixtures: the tiny real-YADE scene and helpers to derive configs from it."""

from __future__ import annotations

import ast
import math
import os
import subprocess
import sys
import tomllib
from pathlib import Path

from yadecal.config import Config, parse_config

ROOT = Path(__file__).resolve().parent.parent
TINY = ROOT / "campaigns" / "tiny.toml"
ANNULAR = ROOT / "campaigns" / "tiny_annular.toml"  # a small annular cell's scene


# Slowest first: with the suite spread over cores a file to a worker, the Slurm file and the
# YADE files start at once, and the unit tests fill the cores at the end.
_FIRST_MARKERS = ("slurm", "yade")


def pytest_collection_modifyitems(items) -> None:
    """Order whole files by their slowest marker (slurm, then yade, then none), keeping
    each file's tests together and in order, so module fixtures are built once."""
    rank: dict[str, int] = {}
    for item in items:
        marks = {mark.name for mark in item.iter_markers()}
        mine = next((k for k, name in enumerate(_FIRST_MARKERS) if name in marks),
                    len(_FIRST_MARKERS))
        rank[item.nodeid.split("::")[0]] = min(rank.get(item.nodeid.split("::")[0], mine), mine)
    items.sort(key=lambda item: rank[item.nodeid.split("::")[0]])


def yadecal(*args, **kwargs) -> subprocess.CompletedProcess:
    """`python -m yadecal ARGS` as a user runs it, its output captured."""
    return subprocess.run([sys.executable, "-m", "yadecal", *map(str, args)],
                          capture_output=True, text=True, **kwargs)


def yadecal_ok(*args) -> subprocess.CompletedProcess:
    """yadecal(ARGS), which must succeed: a failure shows its stderr."""
    done = yadecal(*args)
    assert done.returncode == 0, done.stderr
    return done


def tiny_data() -> dict:
    """The shipped tiny scene as a dict, for tests that change a few keys."""
    return tomllib.loads(TINY.read_text())


def tiny_config(**sections: dict) -> Config:
    """The tiny scene with some keys replaced, e.g. tiny_config(material={"friction_deg": 40})."""
    data = tiny_data()
    for section, values in sections.items():
        data.setdefault(section, {}).update(values)
    return parse_config(data, str(TINY))


def annular_config(**sections: dict) -> Config:
    """campaigns/tiny_annular.toml with some keys replaced (None: removed)."""
    data = tomllib.loads(ANNULAR.read_text())
    for section, values in sections.items():
        merged = data.get(section, {}) | values
        data[section] = {k: v for k, v in merged.items() if v is not None}
    return parse_config(data, str(ANNULAR))


def stand_in_command(directory: Path, name: str, script: str, monkeypatch) -> Path:
    """A shell script named `name` in directory/bin, first on PATH: a test double of a
    batch system's command."""
    bin_dir = directory / "bin"
    bin_dir.mkdir(exist_ok=True)
    command = bin_dir / name
    command.write_text("#!/bin/sh\n" + script)
    command.chmod(0o755)
    monkeypatch.setenv("PATH", f"{bin_dir}{os.pathsep}{os.environ['PATH']}")
    return command


def processes_under(directory: Path) -> list[int]:
    """PIDs whose working directory lies under `directory` (YADE runs in its run dir)."""
    found = []
    for entry in Path("/proc").iterdir():
        try:
            cwd = Path(entry / "cwd").resolve(strict=True)
        except (OSError, RuntimeError):
            continue
        if cwd.is_relative_to(directory.resolve()):
            found.append(int(entry.name))
    return found


def script_constants(script: str) -> dict:
    """The upper-case constants of a rendered script up to its walls, evaluated."""
    statements = []
    for node in ast.parse(script).body:
        if isinstance(node, ast.FunctionDef) and node.name == "cell_walls":
            statements.append(node)
        elif isinstance(node, ast.Assign) and isinstance(node.targets[0], ast.Name):
            if node.targets[0].id.isupper() and node.targets[0].id != "T_START":
                statements.append(node)
            if node.targets[0].id == "WALL_BOXES":
                break
    namespace = {"math": math}
    exec(compile(ast.Module(body=statements, type_ignores=[]), "shear.py", "exec"), namespace)
    return namespace
