"""How a run can end, named once: the failure kinds and a test's status.

Python and the YADE script must agree on every word of `result.json`'s `status`, so each
word is defined here and only here; the script gets the kinds it reports rendered into it as
literals (see scripts.render_shear_script). StrEnum members equal the plain strings, so
result.json files written before these types existed read and compare as they always did.
"""

from __future__ import annotations

from enum import StrEnum


class FailureKind(StrEnum):
    """Why a test (or a stage that tests share) failed; docs/troubleshooting.md explains each."""

    # Seen by yadecal (sim/checks.py) in how YADE ended and what it wrote.
    TIMEOUT = "timeout"
    LAUNCHER_ERROR = "launcher_error"
    KILLED = "killed"
    SCRIPT_ERROR = "script_error"
    BAD_LOG = "bad_log"
    SERVO_LOST = "servo_lost"
    # Diagnosed by the YADE script itself and reported in failure.json; both sides see these.
    EXPLODED = "exploded"
    ESCAPED = "escaped"
    # Diagnosed by the YADE script only.
    BAD_PACKING = "bad_packing"
    NOT_SETTLED = "not_settled"
    NOT_CONSOLIDATED = "not_consolidated"
    NOT_STEADY = "not_steady"
    MISSING_SAMPLE = "missing_sample"


class TestStatus(StrEnum):
    """A test's `status` in result.json: OK, or the kind of its failure (same members and
    values as FailureKind, so `TestStatus(kind) == kind`)."""

    __test__ = False  # not a pytest test class, whatever its name

    _ignore_ = ["kind"]
    OK = "ok"
    for kind in FailureKind:
        vars()[kind.name] = kind.value

    @property
    def failure(self) -> FailureKind | None:
        return None if self is TestStatus.OK else FailureKind(self.value)
