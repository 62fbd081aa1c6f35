"""The annular cell's walls (yadecal/sim/cells/annular.py), checked without YADE: the walls'
faces on their circles, no two walls a resting sphere touches with one normal, the bars
short of both walls, the lid above the trough, the floor and lid over the annulus, the
areas and radii of BoxSection, and the script built from these very walls."""

from __future__ import annotations

import ast
import math

import pytest

from tests.conftest import annular_config, script_constants
from yadecal.config import astm_warning
from yadecal.sim.cells.annular import AnnularCell, config_cell, duplicate_contacts
from yadecal.sim.cells.circular import ring_staves, stave_count
from yadecal.sim.cells.shared import GAP_PER_MIN_RADIUS
from yadecal.sim.scripts import Protocol, render_shear_script

CONFIG = annular_config()
CELL = config_cell(CONFIG, Protocol().min_cloud_packing)
PARTICLES = CONFIG.particles
RADII = (PARTICLES.smallest_radius(), 0.5 * PARTICLES.largest_diameter())
SLOT = GAP_PER_MIN_RADIUS * PARTICLES.smallest_radius()
ANGLES = (0.0, 0.3, math.pi / CELL.staves("outer"), 2.0 * math.pi / 3.0)  # last: a bar pitch
BUILT_LID = CELL.top + CELL.wall + CELL.lid_bar_height  # the lid's bottom face as built


def walls(prefix: str):
    return [w for w in CELL.walls if w.name.startswith(prefix)]


def wall(name: str):
    return next(w for w in CELL.walls if w.name == name)


def face_corners(stave, side: float):
    """The two corners, in plan, of a stave's face on `side` (+1: away from the axis)."""
    c, s = math.cos(stave.angle), math.sin(stave.angle)
    x, y = side * stave.half[0], stave.half[1]
    return [(stave.center[0] + c * x - s * t, stave.center[1] + s * x + c * t) for t in (-y, y)]


@pytest.mark.parametrize(("name", "radius", "facing"), [("outer", CELL.outer, 1.0),
                                                        ("inner", CELL.inner, -1.0)])
def test_each_wall_is_an_even_polygon_of_staves_whose_faces_touch_its_circle(name, radius,
                                                                             facing):
    ring = walls(f"{name}_stave_")
    assert len(ring) == CELL.staves(name) == stave_count(radius, RADII[1])
    assert len(ring) % 2 == 0
    for stave in ring:
        # the outer wall's faces look in at its radius, the inner wall's out at its own
        face = math.hypot(stave.center[0], stave.center[1]) - facing * stave.half[0]
        assert face == pytest.approx(radius, rel=1e-12)
        assert math.atan2(stave.center[1], stave.center[0]) % (2 * math.pi) == pytest.approx(
            stave.angle % (2 * math.pi), abs=1e-12)
        assert stave.center[2] - stave.half[2] == pytest.approx(0.0, abs=1e-15)  # on the floor
        assert stave.center[2] + stave.half[2] == pytest.approx(CELL.top)
    tangent = radius * math.tan(math.pi / len(ring))
    # the outer wall's faces meet at its corners; the inner wall's stop half a slot short
    expected = tangent if name == "outer" else tangent - 0.5 * SLOT
    assert all(s.half[1] == pytest.approx(expected, rel=1e-12) for s in ring)


@pytest.mark.parametrize("angle", ANGLES)
@pytest.mark.parametrize("radius", RADII)
def test_no_resting_sphere_touches_two_walls_with_one_normal(angle, radius):
    assert duplicate_contacts(CELL, angle, radius, CONFIG.box.height) == []


@pytest.mark.parametrize("radius", RADII)
def test_nor_under_the_lid_as_it_is_built(radius):
    assert duplicate_contacts(CELL, 0.0, radius, BUILT_LID) == []


def test_the_check_finds_the_double_contacts_of_an_untrimmed_inner_wall():
    # the inner wall's corners are convex: untrimmed, a sphere resting on one gives both
    # staves one contact point and so one normal
    untrimmed = ring_staves("lower", 0.0, CELL.inner, CELL.staves("inner"), CELL.wall,
                            lambda i: (0.0, CELL.top), facing=-1.0, name="inner")
    others = tuple(w for w in CELL.walls if not w.name.startswith("inner_stave_"))
    cell = AnnularCell(CELL.inner, CELL.outer, CELL.wall, CELL.top, CELL.floor_bar_height,
                       CELL.lid_bar_height, others + tuple(untrimmed))
    for radius in RADII:
        found = duplicate_contacts(cell, 0.0, radius, CONFIG.box.height)
        assert found
        assert all(a.startswith("inner_stave_") and b.startswith("inner_stave_")
                   for _, a, b in found)


@pytest.mark.parametrize(("where", "count", "phase"), [("floor", 8, 0.0), ("lid", 8, 0.5)])
def test_the_bars_stand_evenly_round_the_axis_short_of_both_walls(where, count, phase):
    """The lid's bars half a pitch round from the floor's."""
    bars = walls(f"{where}_bar_")
    assert len(bars) == count == CONFIG.box.bars(where)
    inner_reach = max(math.hypot(*corner) for stave in walls("inner_stave_")
                      for corner in face_corners(stave, 1.0))
    for k, bar in enumerate(bars):
        assert bar.angle == pytest.approx(2.0 * math.pi * (k + phase) / count)
        middle = math.hypot(bar.center[0], bar.center[1])
        assert middle == pytest.approx(0.5 * (CELL.inner + CELL.outer))
        # a slot short of each wall's circle: no face of a bar is a wall's plane
        assert middle - bar.half[0] == pytest.approx(CELL.inner + SLOT)
        assert middle + bar.half[0] == pytest.approx(CELL.outer - SLOT)
        assert middle - bar.half[0] > inner_reach  # past the inner wall's corners too
        assert max(math.hypot(*c) for c in face_corners(bar, 1.0)) < CELL.outer
        assert 2.0 * bar.half[1] == pytest.approx(RADII[1])  # one largest radius thick
    assert SLOT < 2.0 * RADII[0]  # the slot keeps out the smallest sphere


def test_the_floor_s_bars_stand_on_it_and_the_lid_s_hang_from_it():
    floor, lid = wall("floor"), wall("lid")
    assert floor.center[2] + floor.half[2] == pytest.approx(0.0, abs=1e-15)
    lid_face = lid.center[2] - lid.half[2]
    assert lid_face == pytest.approx(BUILT_LID)
    for bar in walls("floor_bar_"):
        assert (bar.center[2] - bar.half[2], bar.center[2] + bar.half[2]) == pytest.approx(
            (0.0, CONFIG.box.floor_bar_height))
        assert bar.part == "lower"
    for bar in walls("lid_bar_"):
        assert (bar.center[2] - bar.half[2], bar.center[2] + bar.half[2]) == pytest.approx(
            (lid_face - CONFIG.box.lid_bar_height, lid_face))
        assert bar.part == "lid"


def test_the_lid_is_built_above_the_walls_top():
    lid_parts = [w for w in CELL.walls if w.part == "lid"]
    assert {w.name for w in lid_parts} == {"lid"} | {w.name for w in walls("lid_bar_")}
    assert min(w.center[2] - w.half[2] for w in lid_parts) >= CELL.top
    # above the loosest pouring cloud and the floor's bars
    assert CELL.top > CONFIG.box.height + CONFIG.box.floor_bar_height


def test_the_floor_and_the_lid_cover_the_annulus():
    assert CELL.outer_corner == pytest.approx(CELL.outer / math.cos(math.pi / CELL.staves("outer")))
    for plate in (wall("floor"), wall("lid")):
        assert plate.center[:2] == (0.0, 0.0) and plate.angle == 0.0
        assert min(plate.half[:2]) >= CELL.outer_corner  # the outer wall's corners too


def test_the_annulus_area_and_radii():
    box = CONFIG.box
    r_i, r_o = 0.5 * box.inner_diameter, 0.5 * box.outer_diameter
    assert box.narrowest() == pytest.approx(r_o - r_i)
    assert box.area() == pytest.approx(math.pi * (r_o**2 - r_i**2), rel=1e-15)
    assert box.mean_radius() == pytest.approx(0.5 * (r_i + r_o), rel=1e-15)
    assert box.span() == pytest.approx(2.0 * math.pi * box.mean_radius(), rel=1e-15)
    # tau = 3 T / (2 pi (R_o^3 - R_i^3)): the shear force tau x area is T / torque_radius
    assert box.torque_radius() * box.area() == pytest.approx(
        2.0 * math.pi * (r_o**3 - r_i**3) / 3.0, rel=1e-14)
    # and against the torque of a uniform tau summed ring by ring
    rings = 20000
    width = (r_o - r_i) / rings
    torque = sum(2.0 * math.pi * r * r * width
                 for r in (r_i + (k + 0.5) * width for k in range(rings)))
    assert torque / box.torque_radius() == pytest.approx(box.area(), rel=1e-8)
    assert r_i < box.mean_radius() < box.torque_radius() < r_o


def test_the_astm_warning_counts_the_largest_diameters_across_the_annulus():
    warning = astm_warning(CONFIG)
    across = CONFIG.box.narrowest() / PARTICLES.largest_diameter()
    assert f"annulus is {across:.1f} largest diameters across" in warning
    wide = annular_config(box={"inner_diameter": 0.1, "outer_diameter": 0.15, "height": 0.014},
                          particles={"count": 38000, "radius": 0.00075})
    assert wide.box.narrowest() >= 10 * wide.particles.largest_diameter()
    assert astm_warning(wide) is None


def test_the_script_builds_these_walls_and_assigns_the_cell_s_literals():
    script = render_shear_script(CONFIG, 1e4, 1)
    assigned = {node.targets[0].id: node.value for node in ast.parse(script).body
                if isinstance(node, ast.Assign) and isinstance(node.targets[0], ast.Name)}
    literal = {name: ast.literal_eval(assigned[name])
               for name in ("INNER_RADIUS", "OUTER_RADIUS", "MEAN_RADIUS", "TORQUE_RADIUS",
                            "FLOOR_BAR_HEIGHT", "LID_BAR_HEIGHT", "WALLS_TOP", "OUTER_CORNER",
                            "WALL_BOXES", "LOG_COLUMNS")}
    box = CONFIG.box
    assert literal["INNER_RADIUS"] == 0.5 * box.inner_diameter == CELL.inner
    assert literal["OUTER_RADIUS"] == 0.5 * box.outer_diameter == CELL.outer
    assert literal["MEAN_RADIUS"] == box.mean_radius()
    assert literal["TORQUE_RADIUS"] == box.torque_radius()
    assert literal["FLOOR_BAR_HEIGHT"] == box.floor_bar_height
    assert literal["LID_BAR_HEIGHT"] == box.lid_bar_height
    assert literal["WALLS_TOP"] == CELL.top and literal["OUTER_CORNER"] == CELL.outer_corner
    assert literal["WALL_BOXES"] == CELL.rows()
    assert literal["LOG_COLUMNS"][-2:] == ["lid_torque_nm", "trough_angle_rad"]
    constants = script_constants(script)
    assert constants["AREA"] == pytest.approx(box.area(), rel=1e-15)
