"""`yadecal init`: a lab sheet (and a sieve table) in, a commented config out whose every
value says why it was chosen. The choices are made by init_scene (cell, spheres),
init_target (parameters) and the rules below (stresses, velocity, travel, stiffness); the
config is then read back by load_config and the target resolved, as `calibrate` will."""

from __future__ import annotations

import os
import tomllib
from dataclasses import dataclass, replace
from pathlib import Path

from yadecal.calibration.init.init_cost import FIGURES, Cost, estimate, trades
from yadecal.calibration.init.init_entries import (
    box_entries,
    material_entries,
    particles_entries,
    shear_entries,
)
from yadecal.calibration.init.init_lab import InitError, LabFacts, read_lab
from yadecal.calibration.init.init_scene import REFERENCE_RADIUS, Scene, Sizes, choose_scene
from yadecal.calibration.init.init_target import parameters, preparation
from yadecal.calibration.init.toml_writer import Entry, render_toml
from yadecal.calibration.target.lab_target import ResolvedTarget, resolve_target
from yadecal.config import (
    BoxSection,
    Config,
    ConfigError,
    astm_warning,
    parse_config,
)
from yadecal.psd import SieveTable, TableError, read_sieve_csv
from yadecal.schema import printable

BUDGET_FACTOR = 2  # calibration.max_simulations: twice the expected tests, the estimate rough
FIRST_LOOK_NOTE = ("--first-look: this scene is below ASTM D3080's proportions, so that "
                   "--particles fills it: its noise, cost and reach are a first look; for a "
                   "calibration of the material, run init again without --first-look")


@dataclass(frozen=True)
class Request:
    lab: Path
    sieve: Path | None
    shape: str
    cell: dict[str, float]  # the cell's sizes given, by box key
    particles: int
    cores: int
    hours: float | None
    output: Path
    density: float
    first_look: bool = False  # a scene below ASTM's proportions when the budget needs it


@dataclass(frozen=True)
class Written:
    text: str
    config: Config  # as load_config reads it, the target resolved
    cost: Cost
    messages: tuple[str, ...]  # the cost, and what to trade when it is over --hours


def initialise(request: Request) -> Written:
    """The config text and what it costs; InitError naming the option on a bad input."""
    facts = read_lab(request.lab)
    sizes = Sizes(_sieve(request.sieve))
    scene = choose_scene(request.shape, given_cell(request), sizes, request.particles,
                         request.first_look)
    sections = _scene_sections(request, facts, scene)
    resolved = _resolve(sections, request.output)
    chosen = parameters(resolved)
    sections["material"] = material_entries(facts, scene, request.density, chosen)
    sections = _after(sections, "shear", "preparation",
                      preparation(resolved, chosen["friction_deg"][0]["start"]))
    sections["target"] += _tolerances(resolved)
    draft = _read_back(_calibration(sections, chosen, 10**5), request.output)
    cost = estimate(draft, request.cores)
    text = render_toml(_header(request, cost), _calibration(sections, chosen, _budget(cost)))
    config = _read_back(text, request.output)
    messages = cost.describe() + [w for w in [astm_warning(config)] if w]
    if scene.first_look:
        messages.append(FIRST_LOOK_NOTE)
    if request.hours is not None and cost.hours > request.hours:
        messages += trades(cost, request.hours, config,
                           lambda count: _fewer(request, sizes, config, count))
    text = render_toml(_header(request, cost, messages), _calibration(
        sections, chosen, _budget(cost)))
    return Written(text, _read_back(text, request.output), cost, tuple(messages))


def _after(sections: dict, before: str, name: str, entries: list) -> dict:
    """The sections with `name` inserted after `before`: the file reads in the usual order."""
    ordered = {}
    for key, value in sections.items():
        ordered[key] = value
        if key == before:
            ordered[name] = entries
    return ordered


def _sieve(path: Path | None) -> SieveTable | None:
    if path is None:
        return None
    shown = printable(str(path))
    try:
        sizes, passing = read_sieve_csv(path.read_text(encoding="utf-8"))
        return SieveTable(sizes, passing)
    except OSError as err:
        raise InitError(f"--sieve: {shown}: cannot read: {err.strerror or err}; give the path "
                        "of the sieve table (CSV size_m,passing)") from None
    except UnicodeDecodeError:
        raise InitError(f"--sieve: {shown}: not UTF-8 text: expected a CSV with the columns "
                        "size_m,passing") from None
    except TableError as err:
        where = "header" if err.row < 0 else f"line {err.row + 2}"
        raise InitError(f"--sieve: {shown}: {where}: {err.message} (docs/psd.md)") from None


_CELL_KEYS = {"rectangular": ("length", "width", "height"), "circular": ("diameter", "height"),
              "annular": ("inner_diameter", "outer_diameter", "height")}
_STANDARD = {"rectangular": "the smallest cell of ASTM D3080's proportions",
             "circular": "the smallest cell of ASTM D3080's proportions",
             "annular": "the smallest annulus of ASTM D3080's proportions across its width"}


def _option(name: str) -> str:
    return "--" + name.replace("_", "-")


def given_cell(request: Request) -> BoxSection | None:
    """The lab's cell from its sizes, or None (the smallest of ASTM's proportions is chosen)."""
    sizes, keys = request.cell, _CELL_KEYS[request.shape]
    for name in sizes:
        if name not in keys and name != "lower_height":
            raise InitError(f"{_option(name)}: a size of another cell kind, not of --cell "
                            f"{request.shape}: give " + " ".join(map(_option, keys)))
    given = {name: value for name, value in sizes.items() if name in keys}
    if "lower_height" in sizes and request.shape != "circular":
        kind = ("the rectangular box has two equal halves" if request.shape == "rectangular"
                else "the annular cell has no split: its sample shears under the lid's bars")
        raise InitError(f"--lower-height: the circular cell's base ring: {kind}; remove it or "
                        "give --cell circular")
    if not given:
        if "lower_height" in sizes:
            raise InitError("--lower-height: needs the cell's sizes: give --diameter and "
                            "--height with it")
        return None
    missing = [name for name in keys if name not in given]
    if missing:
        raise InitError(f"{_option(missing[0])}: missing: --cell {request.shape} needs "
                        + ", ".join(map(_option, keys)) + " together (m), or none of them "
                        f"for {_STANDARD[request.shape]}")
    if request.shape == "annular" and given["inner_diameter"] >= given["outer_diameter"]:
        raise InitError(f"--inner-diameter: {given['inner_diameter']:g} m is not less than "
                        f"--outer-diameter ({given['outer_diameter']:g} m): the annulus lies "
                        "between the two walls, the inner one the smaller")
    return BoxSection(shape=request.shape, **given, lower_height=sizes.get("lower_height"))


def relative(path: Path, output: Path, option: str) -> str:
    """`path` as the config will name it: relative to the config's directory."""
    text = os.path.relpath(path.resolve(), output.resolve().parent)
    try:
        text.encode("utf-8")
    except UnicodeEncodeError:
        raise InitError(f"{option}: {printable(str(path))}: a path that is not UTF-8 cannot be "
                        "written into a TOML config: rename the file") from None
    return text


def _scene_sections(request: Request, facts: LabFacts, scene: Scene) -> dict[str, list[Entry]]:
    """Every section but [material] and [calibration], which wait for the lab's fit."""
    psd = None if request.sieve is None else relative(request.sieve, request.output, "--sieve")
    return {
        "box": box_entries(scene, request.shape),
        "particles": particles_entries(scene, psd, request.density),
        # a placeholder, replaced once the lab's fit says where the calibration starts
        "material": [Entry("young", 5e7, ""), Entry("friction_deg", 20.0, "")],
        "walls": [Entry("friction_deg", 0.0, "deg; smooth walls, as every measured scene: "
                        "wall friction is not calibrated; set the lab cell's if it is known")],
        "shear": shear_entries(facts, scene, request.density),
        "target": [Entry(facts.key, relative(facts.path, request.output, "--lab"),
                         "the lab file: its fit is the target, with its standard errors"),
                   Entry("strength", "peak", "the peak line (a residual column is matched "
                         "too, docs/lab-target.md)")],
        "executor": [Entry("kind", "local", "this machine"),
                     Entry("jobs", request.cores, "--cores: one YADE process per core")],
    }


def _data(sections: dict[str, list[Entry]]) -> dict:
    """The sections as the TOML reader gives them back (dotted names nested)."""
    data: dict = {}
    for name, entries in sections.items():
        table = data
        for part in name.split("."):
            table = table.setdefault(part, {})
        table.update({e.key: e.value for e in entries if e.value is not None})
    return data


def _resolve(sections: dict[str, list[Entry]], output: Path) -> ResolvedTarget:
    """The lab's fit, on the scene as chosen: a lab file `calibrate` would refuse is refused
    here, naming --lab."""
    try:
        return resolve_target(parse_config(_data(sections), str(output)))
    except ConfigError as err:
        if not err.key.startswith("target."):
            raise
        raise InitError(f"--lab: {err.message}") from None


def _tolerances(resolved: ResolvedTarget) -> list[Entry]:
    target = resolved.config.target
    shown = ", ".join(f"{key} = {getattr(target, key):.3g}" for key in resolved.derived)
    return [Entry("phi_tol_deg", None, f"tolerances left out, so derived from the sheet (half "
                  f"the width of its 95% intervals, at least a floor; docs/lab-target.md): "
                  f"{shown}")]


def _calibration(sections: dict[str, list[Entry]], chosen: dict, budget: int) -> dict:
    """The whole config's sections, [calibration] and its parameters added."""
    full = dict(sections)
    full["calibration"] = [
        Entry("method", "joint", "phi and c at once: cohesion moves phi too"),
        Entry("max_simulations", budget, f"{BUDGET_FACTOR} x the expected shear tests (the "
              "estimate above is rough; `calibrate --plan` measures it)")]
    for name, (table, why) in chosen.items():
        full[f"calibration.parameters.{name}"] = [
            Entry(key, float(value), why if key == "start" else "")
            for key, value in table.items()]
    executor = full.pop("executor")
    full["executor"] = executor
    return full


def _read_back(sections: str | dict, output: Path) -> Config:
    """The config as `calibrate` will read it, its target resolved."""
    data = tomllib.loads(sections) if isinstance(sections, str) else _data(sections)
    return resolve_target(parse_config(data, str(output))).config


def _budget(cost: Cost) -> int:
    least = cost.plan_tests + cost.per_line  # the first lines, as config/cross_checks._check_budget
    return max(BUDGET_FACTOR * cost.expected, least)


def _header(request: Request, cost: Cost, messages: list[str] | None = None) -> list[str]:
    return [
        "Written by `yadecal init` from the lab file of [target]"
        + (" and the sieve table of [particles]" if request.sieve else "")
        + ". Each value's comment says why it was chosen and by which rule; change any, then "
        "run `yadecal calibrate --plan` on this file, which measures the noise and the cost "
        "this estimates.",
        "",
        *[line.strip() for line in (messages or cost.describe())],
        f"Figures: {FIGURES}.",
    ]


def _fewer(request: Request, sizes: Sizes, config: Config, count: int) -> Cost | None:
    """The cost of the same config with the scene chosen for a budget of `count`, or None
    when no scale keeps ASTM's proportions."""
    try:
        scene = choose_scene(request.shape, given_cell(request), sizes, count,
                             request.first_look)
    except InitError:
        return None
    particles = config.particles
    if particles.psd_sizes_m is not None:
        particles = replace(particles, count=scene.count, size_scale=scene.scale)
    else:
        particles = replace(particles, count=scene.count,
                            radius=REFERENCE_RADIUS * scene.scale)
    return estimate(replace(config, particles=particles, box=scene.box), request.cores)
