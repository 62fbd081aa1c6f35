"""The annular cell of a ring shear tester (ASTM D6773, the Schulze type): a trough between
an inner and an outer wall with radial bars on its floor, and a lid with radial bars that
reach into the sample from above. The trough turns about the z axis at `shear.velocity` read
at the mean radius; the lid is held (its torque is what the tester's tie rods measure) and
carried up and down by the servo for the normal stress. Built of YADE `Box` bodies, as the
circular cell is (circular.py says why boxes, not facets):

- each wall is a regular polygon of staves standing on the floor up to the top of the
  pouring cloud: the outer wall's faces look in at the outer radius, the inner wall's out
  at the inner radius; both turn with the trough, as a tester's trough walls do;
- the floor is a square plate under the whole annulus; the lid a square plate over it (no
  sphere reaches the corners, and YADE has no Box-Box contact, so the lid may cross the
  inner wall's staves);
- each bar is one box across the annulus, short of both walls by the slot at the shear
  plane of the split cells (no sphere fits in it, no face of a bar is a wall's plane).

Coordinates: the cell's axis is the z axis, the floor's top face z = 0. There is no split:
the sample shears where it is weakest, under the lid's bars.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from yadecal.sim.cells.circular import (
    Stave,
    face_points,
    parallel_contacts,
    ring_staves,
    stave_count,
)
from yadecal.sim.cells.shared import GAP_PER_MIN_RADIUS, walls_top


@dataclass(frozen=True)
class AnnularCell:
    inner: float  # the inner wall's radius
    outer: float  # the outer wall's radius
    wall: float  # wall thickness
    top: float  # top of the walls: above the loosest cloud and the floor's bars
    floor_bar_height: float
    lid_bar_height: float
    walls: tuple[Stave, ...]

    def staves(self, wall: str) -> int:
        return sum(1 for w in self.walls if w.name.startswith(f"{wall}_stave_"))

    @property
    def outer_corner(self) -> float:
        """Distance from the axis to the outer wall's inner corners."""
        return self.outer / math.cos(math.pi / self.staves("outer"))

    def rows(self) -> list[list]:
        return [w.as_row() for w in self.walls]


def bars(part: str, count: int, inner: float, outer: float, thickness: float, z0: float,
         z1: float, slot: float) -> list[Stave]:
    """`count` radial bars evenly round the axis between heights z0 and z1, each reaching
    from `slot` outside the inner wall to `slot` inside the outer one; the lid's half a
    pitch round from the floor's."""
    material = "floor" if part == "lower" else "lid"
    middle, half_length = 0.5 * (inner + outer), 0.5 * (outer - inner) - slot
    rows = []
    for k in range(count):
        angle = 2.0 * math.pi * (k + (0.5 if part == "lid" else 0.0)) / count
        rows.append(Stave(f"{material}_bar_{k}", part, material,
                          (middle * math.cos(angle), middle * math.sin(angle),
                           0.5 * (z0 + z1)),
                          (half_length, 0.5 * thickness, 0.5 * (z1 - z0)), angle))
    return rows


def cell_walls(inner: float, outer: float, r_max: float, r_min: float, top: float,
               floor_bars: int, floor_bar_height: float, lid_bars: int,
               lid_bar_height: float) -> tuple[Stave, ...]:
    """The trough (floor, walls and the floor's bars; part "lower") and the lid with its bars
    (part "lid"), the lid above the walls' top until the script lowers it."""
    wall = 2.0 * r_max
    slot = GAP_PER_MIN_RADIUS * r_min
    thickness = r_max   # of a bar, tangentially
    outer_ring = ring_staves("lower", 0.0, outer, stave_count(outer, r_max), wall,
                             lambda i: (0.0, top), name="outer")
    # Two boxes meeting at a convex corner give a sphere resting on it two contacts with one
    # normal: the inner wall's faces stop half a slot short of their corners.
    inner_ring = ring_staves("lower", 0.0, inner, stave_count(inner, r_max), wall,
                             lambda i: (0.0, top), facing=-1.0, name="inner", trim=0.5 * slot)
    reach = outer / math.cos(math.pi / len(outer_ring)) + wall
    floor = Stave("floor", "lower", "floor", (0.0, 0.0, -0.5 * wall), (reach, reach, 0.5 * wall),
                  0.0)
    lid_face = top + wall + lid_bar_height
    lid = Stave("lid", "lid", "lid", (0.0, 0.0, lid_face + 0.5 * wall),
                (reach - wall, reach - wall, 0.5 * wall), 0.0)
    return (floor, *outer_ring, *inner_ring,
            *bars("lower", floor_bars, inner, outer, thickness, 0.0, floor_bar_height, slot),
            lid, *bars("lid", lid_bars, inner, outer, thickness, lid_face - lid_bar_height,
                       lid_face, slot))


def config_cell(config, min_cloud_packing: float) -> AnnularCell:
    """The cell of a config as its script builds it (min_cloud_packing from the protocol sets
    the walls' height)."""
    box, particles = config.box, config.particles
    largest = particles.largest_diameter()
    r_max, r_min = 0.5 * largest, particles.smallest_radius()
    floor_height = box.bar_height("floor", largest)
    lid_height = box.bar_height("lid", largest)
    top = walls_top(box.height, particles.solid_volume(), box.area(), min_cloud_packing,
                    r_max) + floor_height
    inner, outer = 0.5 * box.inner_diameter, 0.5 * box.outer_diameter
    walls = cell_walls(inner, outer, r_max, r_min, top, box.bars("floor"), floor_height,
                       box.bars("lid"), lid_height)
    return AnnularCell(inner, outer, 2.0 * r_max, top, floor_height, lid_height, walls)


def template_values(config, protocol) -> dict:
    """The cell as data for templates/cell_annular.py.j2: one source for its walls."""
    cell = config_cell(config, protocol.min_cloud_packing)
    box = config.box
    return {"annular_cell": {"walls": cell.rows(), "top": cell.top, "inner": cell.inner,
                             "outer": cell.outer, "outer_corner": cell.outer_corner,
                             "mean_radius": box.mean_radius(),
                             "torque_radius": box.torque_radius(),
                             "floor_bar_height": cell.floor_bar_height,
                             "lid_bar_height": cell.lid_bar_height},
            "grooves": None}


# ---------------------------------------------------------------------------------------------
# Checks used by the tests (pure Python, no YADE)


def turned(stave: Stave, angle: float) -> Stave:
    """The stave after the trough has turned `angle` about the axis."""
    x, y, z = stave.center
    c, s = math.cos(angle), math.sin(angle)
    return Stave(stave.name, stave.part, stave.material, (c * x - s * y, s * x + c * y, z),
                 stave.half, stave.angle + angle)


def wall_spots(cell: AnnularCell, angle: float, sit: float, heights, points: int = 8) -> list:
    """Centres `sit` off each wall's faces, `points` along each face and at its seams, at
    each of `heights`, the trough turned by `angle`: where a sphere rests on a stave or in
    the corner of two."""
    c, s = math.cos(angle), math.sin(angle)
    spots = []
    for wall, radius, inset in (("outer", cell.outer, sit), ("inner", cell.inner, -sit)):
        for x, y in face_points(radius, cell.staves(wall), 0.0, inset, points):
            spots += [(c * x - s * y, s * x + c * y, z) for z in heights]
    return spots


def duplicate_contacts(cell: AnnularCell, angle: float, radius: float, lid_face: float,
                       points: int = 60, parallel: float = 0.999) -> list:
    """Spheres of `radius` resting against the walls (their faces and seams), the floor, the
    bars and the lid (its bottom face at `lid_face`) where particles can be, the trough
    turned by `angle`, that touch two walls with (nearly) the same normal: (center, wall,
    wall) for each."""
    shift = lid_face - (cell.top + cell.wall + cell.lid_bar_height)
    walls = []
    for w in cell.walls:
        if w.part == "lower":
            walls.append(turned(w, angle))
        else:
            x, y, z = w.center
            walls.append(Stave(w.name, w.part, w.material, (x, y, z + shift), w.half, w.angle))
    sit = 0.99 * radius
    heights = (sit, cell.floor_bar_height + sit, 0.5 * lid_face,
               lid_face - cell.lid_bar_height - sit, lid_face - sit)
    spots = []
    for k in range(4 * points):
        theta = 2.0 * math.pi * k / (4 * points)
        for rho in (cell.inner + sit, 0.5 * (cell.inner + cell.outer), cell.outer - sit,
                    cell.inner + 2.0 * radius, cell.outer - 2.0 * radius):
            spots += [(rho * math.cos(theta), rho * math.sin(theta), z) for z in heights]
    spots += wall_spots(cell, angle, sit, heights)
    return parallel_contacts(walls, spots, radius, parallel)
