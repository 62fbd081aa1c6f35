"""Journal: exact-point lookup, durability (fsync) and recovery from a torn last line."""

import json
import math

import numpy as np
import pytest

from yadecal import journal as journal_module
from yadecal.journal import Journal

POINT = {"friction_deg": 0.1 + 0.2, "cohesion": 500.0}
RESULT = {"phi_deg": 31.5, "c_pa": 480.0, "phi_se_deg": math.nan, "c_se_pa": 12.0, "n_tests": 16}


def test_append_and_lookup_survive_a_reload(tmp_path):
    path = tmp_path / "deep" / "dir" / "journal.jsonl"
    journal = Journal(path)
    assert journal.records == [] and journal.lookup(POINT) is None
    journal.append(POINT, RESULT)
    journal.append({"friction_deg": 0.3, "cohesion": 500.0}, {**RESULT, "phi_deg": 1.0})
    for reopened in (journal, Journal(path)):
        record = reopened.lookup(dict(reversed(POINT.items())))  # key order does not matter
        assert record["point"] == POINT
        assert record["result"]["phi_deg"] == 31.5 and math.isnan(record["result"]["phi_se_deg"])
        assert reopened.lookup({"friction_deg": 0.3, "cohesion": 500.0})["result"]["phi_deg"] == 1.0
        assert reopened.lookup({"friction_deg": 0.30000000000000004, "cohesion": 501.0}) is None
        assert len(reopened.records) == 2
    assert len(path.read_text().splitlines()) == 2


def test_numpy_values_are_stored_as_plain_json(tmp_path):
    journal = Journal(tmp_path / "j.jsonl")
    journal.append(POINT, {**RESULT, "taus_pa": np.array([1.0, 2.0]), "n_tests": np.int64(16)})
    assert Journal(journal.path).records[0]["result"]["taus_pa"] == [1.0, 2.0]
    assert journal.records == Journal(journal.path).records


def test_torn_last_line_is_ignored_and_truncated(tmp_path):
    path = tmp_path / "j.jsonl"
    journal = Journal(path)
    journal.append(POINT, RESULT)
    intact = path.read_bytes()
    torn = json.dumps({"point": {"friction_deg": 9.0}, "result": RESULT})[:25]
    path.write_bytes(intact + torn.encode())
    recovered = Journal(path)
    assert len(recovered.records) == 1
    assert path.read_bytes() == intact
    recovered.append({"friction_deg": 9.0, "cohesion": 1.0}, RESULT)
    assert len(Journal(path).records) == 2


def test_corrupt_line_before_the_end_is_an_error(tmp_path):
    path = tmp_path / "j.jsonl"
    Journal(path).append(POINT, RESULT)
    path.write_text("{not json\n" + path.read_text())
    with pytest.raises(ValueError, match=":1: corrupt"):
        Journal(path)


def test_append_is_flushed_and_fsynced_before_returning(tmp_path, monkeypatch):
    path = tmp_path / "j.jsonl"
    synced = []
    real_fsync = journal_module.os.fsync

    def spy(fd):
        synced.append(path.read_text() if path.exists() else None)
        real_fsync(fd)

    monkeypatch.setattr(journal_module.os, "fsync", spy)
    journal = Journal(path)
    journal.append(POINT, RESULT)
    # the file's fsync sees the complete line (it was flushed); the directory entry follows
    assert synced == [path.read_text(), path.read_text()]
    journal.append({"friction_deg": 1.0}, RESULT)
    assert len(synced) == 3 and synced[-1].count("\n") == 2
