# Material card written by yadecal 0.1.0: calibration status CONVERGED after 48 shear tests.
# Calibrated parameters (95% interval of the value that matches the target exactly):
#   friction_deg = 16, 95% interval 10.88 .. 28.24: not identified: the interval spans 43% of the
#       range (identified below 25%)
#   cohesion = 95778, 95% interval 7.154e+04 .. 1.139e+05: identified
# Target against the calibrated point (local model, value +/- 1.96 se):
#   phi: 23.66 +/- 3.26 deg against 24.87 +/- 4.25
#   c: 5593 +/- 1.73e+03 Pa against 4474 +/- 2.47e+03
#   bulk density: 1413 +/- 4.36 kg/m3 against 1402 +/- 24.7
# The test poured its sample at friction 16 deg, consolidated it at 16 deg
# and sheared it at 16 deg, with NewtonIntegrator damping 0.2 and a timestep of
# 0.5 x PWaveTimeStep(); its bonds formed once, after consolidation (bond_contacts).
# Use: see docs/material-card.md (import it, append particle_material() and
# wall_materials() to O.materials, put interaction_loop(...) in O.engines).
from yade.wrapper import (
    CohFrictMat, Ig2_Box_Sphere_ScGeom6D, Ig2_Facet_Sphere_ScGeom6D,
    Ig2_Sphere_Sphere_ScGeom6D, InteractionLoop,
    Ip2_CohFrictMat_CohFrictMat_CohFrictPhys, Law2_ScGeom6D_CohFrictPhys_CohesionMoment,
    MatchMaker,
)

YOUNG = 50000000.0
POISSON = 0.3
FRICTION_RAD = 0.27925268031909267
DENSITY = 2600.0
IS_COHESIVE = True
NORMAL_COHESION = 95778.04954540491
SHEAR_COHESION = 95778.04954540491
MOMENT_ROTATION_LAW = False
ETA_ROLL = 0.0
ALPHA_KR = 2.0
SET_COHESION_NOW = False
SET_COHESION_ON_NEW_CONTACTS = False
USE_INCREMENTAL_FORM = True
ALWAYS_USE_MOMENT_LAW = False
DAMPING = 0.2
WALL_FRICTION_RAD = {'lid': 0.0, 'floor': 0.0, 'side': 0.0}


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
