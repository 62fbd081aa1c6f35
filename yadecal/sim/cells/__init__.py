"""The shear cells yadecal simulates: one module here and one template part per kind
(rectangular, circular, annular), on what every kind shares (shared: the slot, the walls' reach and
height; grooves: a grooved floor and lid for either kind).

A kind is a module of this package (its walls computed in Python, and the checks of them)
and a Jinja part, `templates/cell_KIND.py.j2`, whose macros render what the shared phases of
`templates/shear_test.py.j2` ask of a cell: its dimensions, nominal area and shear plane, its
walls and how they are built, the ring's shift, what counts as outside, the pouring cloud, the
lid's place, the lips' forces, the sheared area and the interior (one largest diameter
inside the walls). A cell that turns its driven part (the annular one: `turns`, and
`lid_bars` for bars that move with the lid) renders its engine, its shear force from the
lid's torque and the functions drive() and travelled() in their place. Adding a kind
touches KINDS, its module and its part (docs/architecture.md).
"""

from __future__ import annotations

from yadecal.sim.cells import annular, circular, rectangular
from yadecal.sim.cells.shared import GAP_PER_MIN_RADIUS

KINDS = {"rectangular": rectangular, "circular": circular, "annular": annular}  # by box.shape


def cell_values(config, protocol) -> dict:
    """The template values of the config's cell: which part renders it and its own data."""
    shape = config.box.shape
    return {"cell_template": f"cell_{shape}.py.j2", "gap_per_min_radius": GAP_PER_MIN_RADIUS,
            **KINDS[shape].template_values(config, protocol)}
