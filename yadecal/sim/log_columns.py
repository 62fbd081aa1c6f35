"""The force log's columns, named once: the YADE script writes its header from
force_log_columns() (rendered into it as a literal) and its rows in that order;
yadecal.sim.analysis reads them."""

from __future__ import annotations

# What every force log must have: read_force_log checks these are present and finite.
REQUIRED_COLUMNS: tuple[str, ...] = (
    "iteration",
    "time_s",
    "shear_displacement_m",
    "shear_force_n",
    "normal_force_n",
    "shear_stress_pa",
    "normal_stress_pa",
    "lid_height_m",
    "unbalanced_force",
    "n_contacts",
    "n_bonds",
)

# The split box's own columns, for the user's corrections of sigma and tau.
SPLIT_BOX_COLUMNS: tuple[str, ...] = (
    "upper_weight_n",
    "lower_lip_force_n",
    "upper_lip_shear_force_n",
    "shear_plane_area_m2",
)

FORCE_LOG_COLUMNS: tuple[str, ...] = REQUIRED_COLUMNS + SPLIT_BOX_COLUMNS

# A turning cell's own (the annular cell): the torque on the held lid, whose shear force
# (tau x area) is this over box.torque_radius(), and how far the trough has turned. It has
# no split: its lips' columns are 0 and its shear plane's area is the annulus.
TURNING_CELL_COLUMNS: tuple[str, ...] = ("lid_torque_nm", "trough_angle_rad")


def force_log_columns(shape: str) -> tuple[str, ...]:
    """The force log's header for a cell of `shape` (box.shape)."""
    return FORCE_LOG_COLUMNS + (TURNING_CELL_COLUMNS if shape == "annular" else ())
