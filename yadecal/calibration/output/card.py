"""The material card of a calibration: the calibrated material as a YADE module a user's own
scene imports (material.py) and as data (material.json).

The card says what the shear test really ran: the particle and wall materials, the match
maker that gives particle-wall pairs the walls' friction, and the contact-law functors with
the flags of templates/shear_test.py.j2.  Every value reaches material.py through the `py`
filter's python_literal, never as config text.
"""

from __future__ import annotations

import math
import textwrap
from pathlib import Path

from yadecal import __version__
from yadecal.calibration.findings.verdict import Outcome
from yadecal.config import Config
from yadecal.sim.scripts import consolidation_friction_deg, preparation_friction_deg, python_literal
from yadecal.sim.store import json_safe, write_atomic, write_json_atomic

WALLS = ("lid", "floor", "side")
LINE_BREAKS = "\n\r\x0b\x0c\x1c\x1d\x1e\x85\u2028\u2029"  # what str.splitlines() splits on
# The test's geometry functors (its walls are Box bodies); the card adds the facet one, which
# changes nothing for boxes and lets a silo's facet walls use the same contact law.
TEST_GEOMETRY_FUNCTORS = ("Ig2_Sphere_Sphere_ScGeom6D", "Ig2_Box_Sphere_ScGeom6D")
CARD_GEOMETRY_FUNCTORS = TEST_GEOMETRY_FUNCTORS + ("Ig2_Facet_Sphere_ScGeom6D",)


def card_data(config: Config, outcome: Outcome) -> dict:
    """material.json: the calibrated material in config keys and YADE attributes, the walls'
    friction, the contact-law flags and what the calibration found (intervals, verdicts)."""
    calibrated = config.with_parameters(**outcome.parameters)
    material, particles = calibrated.material, calibrated.particles
    wall_friction = {wall: config.walls.friction(wall) for wall in WALLS}
    requested = calibrated.preparation.requested_solid_fraction(particles.density)
    return json_safe({
        "yadecal_version": __version__,
        "status": outcome.status.name,
        "material": calibrated.to_dict()["material"],
        "density": particles.density,
        "walls": {f"{wall}_friction_deg": angle for wall, angle in wall_friction.items()},
        "yade": _yade_objects(material, particles.density, wall_friction),
        "protocol": {
            "preparation_method": calibrated.preparation.method,
            # a requested packing tunes each seed's fill: its friction is in final/tests.csv
            "preparation_requested_solid_fraction": requested,
            "preparation_friction_deg": None if requested else preparation_friction_deg(
                calibrated),
            "consolidation_friction_deg": None if requested and (
                calibrated.preparation.consolidate_at_friction) else consolidation_friction_deg(
                calibrated),
            "damping": calibrated.shear.damping,
            "timestep_safety": calibrated.shear.timestep_safety,
            "procedure": calibrated.shear.procedure,
            "cell": calibrated.box.describe(),
        },
        "calibrated": {
            report.name: {"value": report.value, "interval_95": [report.low, report.high],
                          "identified": report.identified, "note": report.note}
            for report in outcome.identification.parameters
        },
        "macros": outcome.values,
        "n_simulations": outcome.n_simulations,
    })


def _yade_objects(material, density: float, wall_friction: dict[str, float]) -> dict:
    """The YADE objects of the card: the materials, the wall-friction MatchMaker, the
    functors and the contact-law flags the tests ran with."""
    cohesive = material.normal_cohesion > 0 or material.shear_cohesion > 0
    rolling = material.rolling_eta > 0
    return {
        "particle_material": {
            "class": "CohFrictMat", "label": "grains",
            "young": material.young, "poisson": material.poisson,
            "frictionAngle": math.radians(material.friction_deg),
            "density": density, "isCohesive": cohesive,
            "normalCohesion": material.normal_cohesion,
            "shearCohesion": material.shear_cohesion,
            "momentRotationLaw": rolling, "etaRoll": material.rolling_eta,
            "alphaKr": material.rolling_stiffness,
        },
        "wall_materials": {
            wall: {
                "class": "CohFrictMat", "label": "wall_" + wall,
                "young": material.young, "poisson": material.poisson,
                "frictionAngle": math.radians(angle), "density": density,
                "isCohesive": False, "momentRotationLaw": False,
            }
            for wall, angle in wall_friction.items()
        },
        "wall_friction": {"class": "MatchMaker", "algo": "min",
                          "frictionAngle": {wall: math.radians(angle)
                                            for wall, angle in wall_friction.items()}},
        "geometry_functors": {"test": list(TEST_GEOMETRY_FUNCTORS),
                              "card": list(CARD_GEOMETRY_FUNCTORS),
                              "updateRotations": False},
        "Ip2_CohFrictMat_CohFrictMat_CohFrictPhys": {
            "setCohesionNow": False, "setCohesionOnNewContacts": False,
            "bond_existing_contacts_once": cohesive,
        },
        "Law2_ScGeom6D_CohFrictPhys_CohesionMoment": {
            "useIncrementalForm": True, "always_use_moment_law": rolling,
        },
    }


def _literal(value: object) -> str:
    return python_literal(float(value) if isinstance(value, int | float)
                          and not isinstance(value, bool) else value)


def _comment(text: str) -> str:
    """One comment line: nothing a line break could turn into code."""
    return "# " + "".join(" " if ch in LINE_BREAKS else ch for ch in str(text))


def _number(value: float | None, spec: str) -> str:
    """A value of the card (None where the model had none) for a comment."""
    return "unknown" if value is None else f"{value:{spec}}"


def _header(card: dict) -> list[str]:
    lines = [
        f"Material card written by yadecal {card['yadecal_version']}: calibration status "
        f"{card['status']} after {card['n_simulations']} shear tests.",
        "Calibrated parameters (95% interval of the value that matches the target exactly):",
    ]
    for name, found in card["calibrated"].items():
        low, high = found["interval_95"]
        verdict = "identified" if found["identified"] else found["note"]
        lines.append(f"  {name} = {found['value']:.6g}, 95% interval {low:.4g} .. {high:.4g}: "
                     f"{verdict}")
    lines.append("Target against the calibrated point (local model, value +/- 1.96 se):")
    for value in card["macros"]:
        se = value["se"]
        lines.append(
            f"  {value['name']}: {_number(value['value'], '.4g')} +/- "
            f"{_number(None if se is None else 1.96 * se, '.3g')} {value['unit']} against "
            f"{value['target']:.4g} +/- {value['tolerance']:.3g}")
    protocol = card["protocol"]
    lines += [
        f"The test ran in the {protocol['cell']} ({protocol['procedure']} procedure).",
        f"It filled its sample ({protocol['preparation_method']}) {_fill(protocol)}, "
        f"consolidated it at {_friction(protocol['consolidation_friction_deg'])}",
        f"and sheared it at {card['material']['friction_deg']:.6g} deg, with NewtonIntegrator "
        f"damping {protocol['damping']:.4g} and a timestep of",
        f"{protocol['timestep_safety']:.3g} x PWaveTimeStep(); its bonds formed once, after "
        "consolidation (bond_contacts).",
    ]
    return [_comment(part) for line in lines
            for part in textwrap.wrap(line, 96, subsequent_indent="      ")]


def _fill(protocol: dict) -> str:
    fraction = protocol["preparation_requested_solid_fraction"]
    if fraction is None:
        return f"at friction {protocol['preparation_friction_deg']:.4g} deg"
    return (f"to a solid fraction of {fraction:.4g}, each seed at the friction tuned for it "
            "(final/tests.csv)")


def _friction(angle: float | None) -> str:
    return "the fill's friction" if angle is None else f"{angle:.4g} deg"


MODULE_BODY = '''

def particle_material(label="grains"):
    """The calibrated particle material (append it to O.materials)."""
    return CohFrictMat(
        young=YOUNG, poisson=POISSON, frictionAngle=FRICTION_RAD, density=DENSITY,
        isCohesive=IS_COHESIVE, normalCohesion=NORMAL_COHESION, shearCohesion=SHEAR_COHESION,
        momentRotationLaw=MOMENT_ROTATION_LAW, etaRoll=ETA_ROLL, alphaKr=ALPHA_KR, label=label)


def wall_materials():
    """The test's wall materials by name ("lid", "floor", "side"), each with its friction."""
    return {
        name: CohFrictMat(
            young=YOUNG, poisson=POISSON, frictionAngle=angle, density=DENSITY,
            isCohesive=False, momentRotationLaw=False, label="wall_" + name)
        for name, angle in WALL_FRICTION_RAD.items()
    }


def wall_friction(particle_id, wall_ids):
    """YADE gives a contact the smaller friction of its two materials; this gives each
    particle-wall pair its wall's own friction. wall_ids: {name: O.materials id}."""
    return MatchMaker(
        matches=[(particle_id, wall_ids[name], WALL_FRICTION_RAD[name]) for name in wall_ids],
        algo="min")


def interaction_loop(particle_id, wall_ids):
    """The test's contact model: ScGeom6D geometry (spheres, boxes, facets), CohFrictPhys
    with the walls' friction, the cohesion-moment law with the test's flags."""
    return InteractionLoop(
        [Ig2_Sphere_Sphere_ScGeom6D(updateRotations=False), Ig2_Box_Sphere_ScGeom6D(),
         Ig2_Facet_Sphere_ScGeom6D()],
        [Ip2_CohFrictMat_CohFrictMat_CohFrictPhys(
            setCohesionNow=SET_COHESION_NOW,
            setCohesionOnNewContacts=SET_COHESION_ON_NEW_CONTACTS,
            frictAngle=wall_friction(particle_id, wall_ids), label="bonding")],
        [Law2_ScGeom6D_CohFrictPhys_CohesionMoment(
            useIncrementalForm=USE_INCREMENTAL_FORM,
            always_use_moment_law=ALWAYS_USE_MOMENT_LAW)],
    )


def bond_contacts(loop):
    """Bond every particle contact at the next step, as the test did once its sample was
    consolidated; True when the material is cohesive (else nothing to bond)."""
    if IS_COHESIVE:
        loop.physDispatcher.functors[0].setCohesionNow = True
    return IS_COHESIVE
'''


def material_module(card: dict) -> str:
    """material.py: module constants (Python literals) and the functions that build the
    materials and the InteractionLoop in the importing scene's O."""
    particle = card["yade"]["particle_material"]
    ip2 = card["yade"]["Ip2_CohFrictMat_CohFrictMat_CohFrictPhys"]
    law2 = card["yade"]["Law2_ScGeom6D_CohFrictPhys_CohesionMoment"]
    walls = card["yade"]["wall_friction"]["frictionAngle"]
    constants = {
        "YOUNG": particle["young"], "POISSON": particle["poisson"],
        "FRICTION_RAD": particle["frictionAngle"], "DENSITY": particle["density"],
        "IS_COHESIVE": particle["isCohesive"], "NORMAL_COHESION": particle["normalCohesion"],
        "SHEAR_COHESION": particle["shearCohesion"],
        "MOMENT_ROTATION_LAW": particle["momentRotationLaw"], "ETA_ROLL": particle["etaRoll"],
        "ALPHA_KR": particle["alphaKr"],
        "SET_COHESION_NOW": ip2["setCohesionNow"],
        "SET_COHESION_ON_NEW_CONTACTS": ip2["setCohesionOnNewContacts"],
        "USE_INCREMENTAL_FORM": law2["useIncrementalForm"],
        "ALWAYS_USE_MOMENT_LAW": law2["always_use_moment_law"],
        "DAMPING": card["protocol"]["damping"],
    }
    lines = _header(card) + [
        "# Use: see docs/material-card.md (import it, append particle_material() and",
        "# wall_materials() to O.materials, put interaction_loop(...) in O.engines).",
        "from yade.wrapper import (",
        "    CohFrictMat, Ig2_Box_Sphere_ScGeom6D, Ig2_Facet_Sphere_ScGeom6D,",
        "    Ig2_Sphere_Sphere_ScGeom6D, InteractionLoop,",
        "    Ip2_CohFrictMat_CohFrictMat_CohFrictPhys, Law2_ScGeom6D_CohFrictPhys_CohesionMoment,",
        "    MatchMaker,",
        ")",
        "",
    ]
    lines += [f"{name} = {_literal(value)}" for name, value in constants.items()]
    lines.append("WALL_FRICTION_RAD = {" + ", ".join(
        f"{python_literal(wall)}: {_literal(angle)}" for wall, angle in walls.items()
        if wall in WALLS) + "}")
    return "\n".join(lines) + "\n" + MODULE_BODY


def write_card(config: Config, outcome: Outcome, out: Path) -> dict:
    """material.json and material.py into `out`; returns the card's data."""
    card = card_data(config, outcome)
    write_json_atomic(out / "material.json", card)
    text = material_module(card)
    write_atomic(out / "material.py", lambda tmp: tmp.write_text(text))
    return card
