"""The material card in real YADE: a fresh scene imports material.py and gets the calibrated
values back from its bodies' materials, its functors' flags and its contacts.

The card comes from a calibration on the test double (tests/test_card.py); only the scene
that uses it runs in YADE: two spheres on a floor box, two steps.
"""

from __future__ import annotations

import json
import math

import pytest

from tests.test_card import double_calibration
from yadecal.sim.engine import find_engine, run_script

pytestmark = pytest.mark.yade

MATERIAL_ATTRIBUTES = (
    "young", "poisson", "frictionAngle", "density", "isCohesive", "normalCohesion",
    "shearCohesion", "momentRotationLaw", "etaRoll", "alphaKr",
)

# A user's scene: the card's materials on a floor box and two touching spheres, its
# InteractionLoop, one step, the bonds the test made after consolidation, one step more.
SCENE = '''
import json
import sys

sys.path.insert(0, {card_dir!r})
from yade import *  # noqa: F401,F403
from yade import utils

import material as card

grains = O.materials.append(card.particle_material())
walls = {{name: O.materials.append(m) for name, m in card.wall_materials().items()}}
floor = O.bodies.append(utils.box((0, 0, -0.001), (0.01, 0.01, 0.001), fixed=True,
                                  material=walls["floor"]))
lower = O.bodies.append(utils.sphere((0, 0, 0.00095), 0.001, material=grains))
upper = O.bodies.append(utils.sphere((0, 0, 0.00285), 0.001, material=grains))
loop = card.interaction_loop(grains, walls)
O.engines = [ForceResetter(), InsertionSortCollider([Bo1_Sphere_Aabb(), Bo1_Box_Aabb()]), loop,
             NewtonIntegrator(damping=card.DAMPING, gravity=(0, 0, -9.81))]
O.dt = 0.1 * utils.PWaveTimeStep()
O.run(1, True)
bonded = card.bond_contacts(loop)
O.run(1, True)
ip2 = loop.physDispatcher.functors[0]
law2 = loop.lawDispatcher.functors[0]
contacts = {{}}
for contact in O.interactions:
    if contact.isReal:
        kind = "wall" if floor in (contact.id1, contact.id2) else "particles"
        contacts[kind] = {{"tan_friction": contact.phys.tangensOfFrictionAngle,
                          "bonded": not contact.phys.cohesionBroken,
                          "normal_adhesion": contact.phys.normalAdhesion}}
found = {{
    "particle": {{a: getattr(O.bodies[lower].material, a) for a in {attributes!r}}},
    "floor": {{a: getattr(O.bodies[floor].material, a) for a in {attributes!r}}},
    "ip2": {{"setCohesionOnNewContacts": ip2.setCohesionOnNewContacts}},
    "law2": {{"useIncrementalForm": law2.useIncrementalForm,
              "always_use_moment_law": law2.always_use_moment_law}},
    "ig2": [type(f).__name__ for f in loop.geomDispatcher.functors],
    "bonded": bonded,
    "contacts": contacts,
}}
with open("found.json", "w") as handle:
    json.dump(found, handle)
'''


def test_a_fresh_yade_scene_gets_the_calibrated_material_from_material_py(tmp_path):
    # walls rougher than the particles: the match maker, not YADE's minimum, sets their friction
    config, outcome, out = double_calibration(
        tmp_path, **{"walls.friction_deg": 40.0, "walls.lid_friction_deg": 10.0,
                     "material.rolling_eta": 0.3})
    card = json.loads((out / "material.json").read_text())
    scene = tmp_path / "scene"
    scene.mkdir()
    script = scene / "scene.py"
    script.write_text(SCENE.format(card_dir=str(out), attributes=MATERIAL_ATTRIBUTES))
    run = run_script(find_engine(config.yade.executable), script, 1, 300.0)
    assert run.exit_code == 0, (scene / "stderr.txt").read_text()[-3000:]
    found = json.loads((scene / "found.json").read_text())

    particle = card["yade"]["particle_material"]
    assert found["particle"] == {a: particle[a] for a in MATERIAL_ATTRIBUTES}
    assert found["particle"]["frictionAngle"] == math.radians(outcome.parameters["friction_deg"])
    assert found["particle"]["normalCohesion"] == outcome.parameters["cohesion"]
    floor = card["yade"]["wall_materials"]["floor"]
    assert found["floor"]["frictionAngle"] == floor["frictionAngle"] == math.radians(40.0)
    assert found["ip2"]["setCohesionOnNewContacts"] is False
    assert found["law2"] == card["yade"]["Law2_ScGeom6D_CohFrictPhys_CohesionMoment"]
    assert found["law2"]["always_use_moment_law"] is True  # rolling resistance on
    assert set(card["yade"]["geometry_functors"]["test"]) <= set(found["ig2"])

    contacts = found["contacts"]
    assert found["bonded"] is True and contacts["particles"]["bonded"] is True
    radius = 0.001
    assert contacts["particles"]["normal_adhesion"] == pytest.approx(
        outcome.parameters["cohesion"] * radius**2, rel=1e-9)
    assert contacts["particles"]["tan_friction"] == pytest.approx(
        math.tan(particle["frictionAngle"]), rel=1e-12)
    assert contacts["wall"]["bonded"] is False  # walls are never cohesive
    assert contacts["wall"]["tan_friction"] == pytest.approx(math.tan(math.radians(40.0)),
                                                             rel=1e-12)
