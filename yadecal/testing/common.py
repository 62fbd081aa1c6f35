"""What every double of a failure-line evaluation shares: the line it returns and the seeds
of its noise."""

from __future__ import annotations

import struct
import zlib
from dataclasses import dataclass

import numpy as np

from yadecal.estimate import HasEstimate, LineEstimate
from yadecal.line.fitting import fit_failure_line


@dataclass
class Line(HasEstimate):
    """TEST DOUBLE of calibration.run.LineEvaluation: a fitted line and its tests' records."""

    estimate: LineEstimate
    n_tests: int
    tests: list

    @classmethod
    def fitted(cls, tests: list[dict]):
        """The line fitted to the tests' normal and peak shear stresses."""
        fit = fit_failure_line([t["normal_stress_pa"] for t in tests],
                               [t["peak_shear_stress_pa"] for t in tests])
        return cls(fit.estimate, len(tests), tests)

    def to_dict(self) -> dict:
        return {"tests": self.tests}


def noise_rng(*numbers: float) -> np.random.Generator:
    """A generator seeded from floats: a test's noise depends on its point, seed and stress
    only, so a resumed or reordered run sees the same numbers."""
    return np.random.default_rng(zlib.crc32(struct.pack(f"{len(numbers)}d", *numbers)))
