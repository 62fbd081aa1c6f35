"""The circular cell: a fixed base ring, a shear ring on top of it and a lid, as a Jenike cell
(ASTM D6128) or a circular direct shear box (D3080) has them, built of YADE `Box` bodies.

Each ring is a regular polygon of STAVES boxes standing on its sides, their inner faces at the
ring's radius. Boxes rather than facets: the facet geometry makes a wall stiffer than a Box of
the same material (kn 1.33x, kr 2.7x) and gives a sphere on the shared edge of two coplanar
triangles two contacts; a polygon of boxes has no coplanar seam inside the rings (adjacent
inner faces meet at 360/STAVES degrees, a corner a sphere truly touches twice), and the box's
servo gain, contact law and functors serve both kinds. As in the box:

- the staves reach radially past the full travel and the start offset, so the base ring's
  top faces are the *lower lip* carrying the shear ring's particles that overhang the base
  ring, and the shear ring's bottom faces the *ring lip* covering the base ring's particles
  it leaves behind;
- the two rings are a slot of GAP_PER_MIN_RADIUS smallest radii apart, and every other stave
  sits STAGGER smallest radii lower (base ring) or higher (shear ring), so the lips' faces of
  two neighbouring staves are never one plane where a sphere could rest on both;
- the floor and the lid are square plates: their one face covers the whole circle, and no
  sphere can reach their corners outside the rings.

Coordinates: (x, y, z) = (shear direction, across, up); the base ring's axis is the z axis;
the shear ring's axis starts at x = -initial_offset and moves with the shear.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from yadecal.sim.cells import grooves
from yadecal.sim.cells.shared import GAP_PER_MIN_RADIUS, overhang, walls_top

STAGGER = 0.1  # every other stave's lip face offset, in smallest radii
MIN_STAVES, MAX_STAVES = 24, 96  # even; 96 keeps neighbouring faces 3.75 deg apart


@dataclass(frozen=True)
class Stave:
    """One wall: which part moves it, its wall material, its centre, half sizes (its own x
    radial, y tangential) and its turn about z."""

    name: str
    part: str  # "lower" (fixed), "upper" (moves with the shear), "lid" (servo and shear)
    material: str  # "floor", "side" or "lid"
    center: tuple[float, float, float]
    half: tuple[float, float, float]
    angle: float  # rad about z

    def as_row(self) -> list:
        """Plain data for the script: [name, part, material, cx, cy, cz, hx, hy, hz, angle]."""
        return [self.name, self.part, self.material, *self.center, *self.half, self.angle]


@dataclass(frozen=True)
class CircularCell:
    radius: float  # inner radius of both rings (their faces' distance from the axis)
    plane: float  # height of the shear plane
    wall: float  # wall thickness
    reach: float  # how far the staves reach past the inner radius: travel, offset, 2 r_max
    gap: float  # slot between the rings
    stagger: float  # every other stave's lip offset
    top: float  # top of the shear ring's staves
    offset: float  # the shear ring's start offset against x
    walls: tuple[Stave, ...]

    @property
    def staves(self) -> int:
        return sum(1 for w in self.walls if w.name.startswith("lower_stave_"))

    @property
    def corner(self) -> float:
        """Distance from a ring's axis to its staves' inner corners."""
        return self.radius / math.cos(math.pi / self.staves)

    def rows(self) -> list[list]:
        return [w.as_row() for w in self.walls]


def stave_count(radius: float, r_max: float) -> int:
    """About one stave per largest radius of circumference / pi, even (so the staggered
    neighbours alternate all round), within MIN_STAVES and MAX_STAVES."""
    wanted = 2 * round(math.pi * radius / (2.0 * r_max))
    return min(max(wanted, MIN_STAVES), MAX_STAVES)


def ring_staves(part: str, axis_x: float, radius: float, count: int, thickness: float,
                z_range, facing: float = 1.0, name: str = "",
                trim: float = 0.0) -> list[Stave]:
    """`count` staves of a ring about (axis_x, 0), their faces toward the axis at `radius`
    (`facing` -1: away from it, an annulus's inner wall); z_range(i) gives stave i's bottom
    and top; each is named `name` (else `part`) + "_stave_" + i. `trim` narrows each face at
    both ends, leaving a notch at every corner."""
    half_width = radius * math.tan(math.pi / count) - trim
    staves = []
    for i in range(count):
        angle = 2.0 * math.pi * i / count
        middle = radius + facing * 0.5 * thickness
        z0, z1 = z_range(i)
        staves.append(Stave(f"{name or part}_stave_{i}", part, "side",
                            (axis_x + middle * math.cos(angle), middle * math.sin(angle),
                             0.5 * (z0 + z1)),
                            (0.5 * thickness, half_width, 0.5 * (z1 - z0)), angle))
    return staves


def cell_walls(radius: float, plane: float, r_max: float, r_min: float, reach: float,
               top: float, offset: float, count: int) -> tuple[Stave, ...]:
    """The floor, both rings and the lid at zero shear displacement."""
    wall = 2.0 * r_max
    gap = GAP_PER_MIN_RADIUS * r_min
    step = STAGGER * r_min
    thickness = reach + wall
    outer = radius + thickness
    floor = Stave("floor", "lower", "floor", (-0.5 * offset, 0.0, -0.5 * wall),
                  (outer + 0.5 * offset, outer, 0.5 * wall), 0.0)
    lower = ring_staves("lower", 0.0, radius, count, thickness,
                  lambda i: (0.0, plane - 0.5 * gap - step * (i % 2)))
    upper = ring_staves("upper", -offset, radius, count, thickness,
                  lambda i: (plane + 0.5 * gap + step * (i % 2), top))
    lid = Stave("lid", "lid", "lid", (-offset, 0.0, top + 1.5 * wall),
                (radius, radius, 0.5 * wall), 0.0)
    return (floor, *lower, *upper, lid)


def config_cell(config, min_cloud_packing: float) -> CircularCell:
    """The cell of a config as its script builds it (min_cloud_packing from the protocol sets
    the shear ring's height)."""
    box, particles = config.box, config.particles
    r_max, r_min = 0.5 * particles.largest_diameter(), particles.smallest_radius()
    radius, plane, offset = 0.5 * box.diameter, box.shear_plane(), config.shear.initial_offset
    top = walls_top(box.height, particles.solid_volume(), box.area(), min_cloud_packing, r_max)
    reach = overhang(config) + offset
    count = stave_count(radius, r_max)
    walls = cell_walls(radius, plane, r_max, r_min, reach, top, offset, count)
    return CircularCell(radius, plane, 2.0 * r_max, reach, GAP_PER_MIN_RADIUS * r_min,
                        STAGGER * r_min, top, offset, walls)


def lens_area(radius: float, distance: float) -> float:
    """Area where two circles of `radius` whose centres are `distance` apart overlap: the
    shear plane's sheared area at that relative displacement."""
    d = min(abs(distance), 2.0 * radius)
    return (2.0 * radius**2 * math.acos(d / (2.0 * radius))
            - 0.5 * d * math.sqrt(4.0 * radius**2 - d * d))


def template_values(config, protocol) -> dict:
    """The cell as data for templates/cell_circular.py.j2: one source for its walls."""
    cell = config_cell(config, protocol.min_cloud_packing)
    r = cell.radius
    return {"circular_cell": {"walls": cell.rows(), "gap": cell.gap, "top": cell.top,
                              "corner": cell.corner, "plane": cell.plane, "radius": r},
            **grooves.template_values(config, (-r, r), (-cell.offset - r, -cell.offset + r),
                                      (-r, r), cell.top + cell.wall)}


# ---------------------------------------------------------------------------------------------
# Checks used by the tests (pure Python, no YADE)


def shifted(stave: Stave, dx: float) -> Stave:
    x, y, z = stave.center
    return Stave(stave.name, stave.part, stave.material, (x + dx, y, z), stave.half, stave.angle)


def contacts(walls, center, radius: float) -> list[tuple[str, tuple[float, float, float], float]]:
    """Walls a sphere touches, as YADE's Ig2_Box_Sphere sees a turned box: the closest point of
    each box, in its own frame, closer than the radius; (name, unit normal, penetration)."""
    found = []
    for w in walls:
        c, s = math.cos(w.angle), math.sin(w.angle)
        dx, dy, dz = (center[k] - w.center[k] for k in range(3))
        local = (c * dx + s * dy, -s * dx + c * dy, dz)
        closest = [min(max(local[k], -w.half[k]), w.half[k]) for k in range(3)]
        d = [local[k] - closest[k] for k in range(3)]
        dist = math.sqrt(sum(v * v for v in d))
        if 0.0 < dist < radius:
            normal = (c * d[0] - s * d[1], s * d[0] + c * d[1], d[2])
            found.append((w.name, tuple(v / dist for v in normal), radius - dist))
    return found


def face_points(radius: float, count: int, axis_x: float, inset: float, points: int):
    """(x, y) at `inset` from a ring's inner faces, `points` along each face, its seams too
    (a negative inset: outside faces that look away from the axis, an annulus's inner wall)."""
    half_width = radius * math.tan(math.pi / count)
    for i in range(count):
        angle = 2.0 * math.pi * i / count
        c, s = math.cos(angle), math.sin(angle)
        for k in range(points + 1):
            t = half_width * (2.0 * k / points - 1.0)
            yield axis_x + (radius - inset) * c - t * s, (radius - inset) * s + t * c


def _lip_height(cell: CircularCell, part: str, x: float, y: float) -> float:
    """The lip face of the stave of `part` whose angle takes in (x, y), relative to its axis."""
    sector = round(math.atan2(y, x) / (2.0 * math.pi / cell.staves)) % cell.staves
    wall = next(w for w in cell.walls if w.name == f"{part}_stave_{sector}")
    return wall.center[2] + (wall.half[2] if part == "lower" else -wall.half[2])


def resting_spheres(cell: CircularCell, shift: float, radius: float, depth: float = 0.01,
                    points: int = 8, grid: int = 40):
    """Spheres of `radius` pressed `depth` x radius into the cell's faces where particles can
    be at shear displacement `shift`: against each ring's inner faces (their seams too), on
    the floor, on the lower lip beyond the base ring and under the ring lip beyond the ring."""
    r, n, sit = cell.radius, cell.staves, radius * (1.0 - depth)
    upper_x = shift - cell.offset
    found = []
    for x, y in face_points(r, n, 0.0, sit, points):
        found += [(x, y, z) for z in (radius, 0.5 * cell.plane, cell.plane - radius)]
    for x, y in face_points(r, n, upper_x, sit, points):
        found += [(x, y, z) for z in (cell.plane + radius, cell.top - radius)]
    span = r + abs(upper_x)
    grid_points = [(-span + 2.0 * span * i / grid + min(upper_x, 0.0),
                    -span + 2.0 * span * j / grid)
                   for i in range(grid + 1) for j in range(grid + 1)]
    found += [(x, y, sit) for x, y in grid_points if math.hypot(x, y) <= r - radius]
    # the lips, on a grid and along the seams between two staves, where their faces meet
    corner = cell.corner
    sides = ((0.0, upper_x, "lower", 1.0), (upper_x, 0.0, "upper", -1.0))
    for axis_x, other_x, part, side in sides:
        seams = [(axis_x + (corner + radius * f) * math.cos(a), (corner + radius * f) * math.sin(a))
                 for a in (2.0 * math.pi * (i + 0.5) / n for i in range(n))
                 for f in (0.0, 0.05, 0.1, 0.2, 0.4)]
        for x, y in grid_points + seams:
            if math.hypot(x - other_x, y) <= r - radius and math.hypot(x - axis_x, y) > r:
                found.append((x, y, _lip_height(cell, part, x - axis_x, y) + side * sit))
    return found


def duplicate_contacts(cell: CircularCell, shift: float, radius: float,
                       parallel: float = 0.999) -> list:
    """Resting spheres (resting_spheres) that touch two walls with (nearly) the same normal:
    (center, wall, wall) for each."""
    walls = [shifted(w, shift) if w.part in ("upper", "lid") else w for w in cell.walls]
    return parallel_contacts(walls, resting_spheres(cell, shift, radius), radius, parallel)


def parallel_contacts(walls, centers, radius: float, parallel: float) -> list:
    """Of spheres of `radius` at `centers`, those resting on walls (pressed into none) that
    touch two with (nearly) the same normal: (center, wall, wall) for each."""
    found = []
    for center in centers:
        touched = contacts(walls, center, radius)
        if any(depth > 0.015 * radius for _, _, depth in touched):
            continue  # pressed into another wall: not where a sphere can rest
        for m in range(len(touched)):
            for k in range(m + 1, len(touched)):
                a, b = touched[m][1], touched[k][1]
                if sum(a[i] * b[i] for i in range(3)) > parallel:
                    found.append((center, touched[m][0], touched[k][0]))
    return found
