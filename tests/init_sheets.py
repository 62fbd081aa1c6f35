"""Lab sheets for the tests of `yadecal init`: a line's tests, curves and a Jenike sheet,
made from a chosen phi and c so that the choices can be checked against them."""

from __future__ import annotations

import math
from pathlib import Path

STRESSES = (10e3, 20e3, 30e3, 40e3)
NOISE = (0.97, 1.03, 1.01, 0.99)  # each sample's factor on the line: some scatter to fit


def line_sheet(path: Path, phi_deg: float, c_pa: float, density: bool = False) -> Path:
    slope = math.tan(math.radians(phi_deg))
    header = "sample,normal_stress_pa,peak_shear_stress_pa" + (",bulk_density_kg_m3"
                                                             if density else "")
    rows = [header]
    for k, sample in enumerate(("A", "B")):
        for j, sigma in enumerate(STRESSES):
            tau = (slope * sigma + c_pa) * NOISE[(j + k) % 4]
            extra = f",{1400 + 3 * j + k}" if density else ""
            rows.append(f"{sample},{sigma},{tau:.1f}{extra}")
    return _write(path, rows)


def few_tests_sheet(path: Path, phi_deg: float) -> Path:
    """One cohesionless test at each of three stresses: the smallest sheet init takes, so the
    plan's lines are 3 tests, and friction its only parameter."""
    slope = math.tan(math.radians(phi_deg))
    rows = ["normal_stress_pa,peak_shear_stress_pa"]
    rows += [f"{sigma},{slope * sigma * NOISE[j]:.1f}" for j, sigma in enumerate(STRESSES[:3])]
    return _write(path, rows)


def curves_sheet(path: Path, phi_deg: float, c_pa: float, travel: float = 0.003) -> Path:
    slope = math.tan(math.radians(phi_deg))
    rows = ["sample,normal_stress_pa,shear_displacement_m,shear_stress_pa"]
    for k, sample in enumerate(("A", "B")):
        for j, sigma in enumerate(STRESSES[:3]):
            peak = (slope * sigma + c_pa) * NOISE[(j + k) % 4]
            for i in range(31):
                x = travel * i / 30
                tau = peak * min(x / (0.3 * travel), 1.0 - 0.2 * max(x / travel - 0.3, 0.0))
                rows.append(f"{sample}{j},{sigma},{x:.6f},{tau:.1f}")
    return _write(path, rows)


def jenike_sheet(path: Path, phi_deg: float, c_pa: float, preshear: float = 10e3) -> Path:
    slope = math.tan(math.radians(phi_deg))
    rows = ["sample,kind,normal_stress_pa,shear_stress_pa"]
    for k, sample in enumerate(("cell 1", "cell 2", "cell 3")):
        rows.append(f"{sample},preshear,{preshear},{(slope * preshear + c_pa) * 0.95:.1f}")
        for j, sigma in enumerate((2e3, 4e3, 6e3, 8e3)):
            tau = (slope * sigma + c_pa) * NOISE[(j + k) % 4]
            rows.append(f"{sample},failure,{sigma},{tau:.1f}")
    return _write(path, rows)


def _write(path: Path, rows: list[str]) -> Path:
    path.write_text("\n".join(rows) + "\n")
    return path
