"""The checker of documented output keys (tests/output_keys.py), and the keys of a
yield_locus.json as the code writes it, without YADE (tests/test_card.py checks a
calibration.json; the real-YADE tests check a real tiny run's files the same way)."""

from __future__ import annotations

import json

import pytest

from tests.output_keys import assert_documented, compare, documented
from yadecal.line.yield_locus import SeedLocus, evaluate_yield_locus

SECTION = """# Outputs

## `run.json` keys

Text with `not_a_key` in it.

- `status`, `count`: why and how many.
- `parameters.NAME.interval`: per parameter, an interval
  that wraps, `still_not_a_key`.
- `spread.SIGMA`: per normal stress.
- `steps[].kind`, `steps[].parameters.NAME`: per step.
- `error` (when it failed, the only key): why.

## `other.json` keys

- `elsewhere`: another file's.
"""
RUN = {"status": "ok", "count": 2, "parameters": {"cohesion": {"interval": [0, 1]}},
       "spread": {"10000.0": 3.0}, "steps": [{"kind": "a", "parameters": {"cohesion": 1.0}}]}


def keys():
    return documented("run.json", SECTION)


def test_a_section_lists_its_bullets_keys_only():
    assert [(k.path, k.conditional) for k in keys()] == [
        ("status", False), ("count", False), ("parameters.NAME.interval", False),
        ("spread.SIGMA", False), ("steps[].kind", False), ("steps[].parameters.NAME", False),
        ("error", True)]


def test_a_run_with_the_documented_keys_passes_placeholders_and_all():
    assert compare(RUN, keys()) == ([], [])


def test_an_undocumented_key_fails_also_under_a_placeholder():
    run = RUN | {"new": 1, "parameters": {"cohesion": {"interval": [0, 1], "width": 1}}}
    assert compare(run, keys()) == (["new", "parameters.cohesion.width"], [])


def test_a_documented_key_the_run_lacks_fails_unless_it_is_conditional():
    run = {key: value for key, value in RUN.items() if key != "count"}
    assert compare(run, keys()) == ([], ["count"])
    run = RUN | {"steps": [{"kind": "a"}]}
    assert compare(run, keys()) == ([], ["steps[].parameters.NAME"])


def test_an_empty_list_or_object_stands_for_its_documented_elements():
    assert compare(RUN | {"steps": [], "parameters": {}}, keys()) == ([], [])
    assert compare(RUN | {"stages": []}, keys()) == (["stages"], [])


def test_a_placeholder_matches_one_name_not_a_path():
    run = RUN | {"parameters": {"a.b": {"interval": [0, 1]}}}
    assert compare(run, keys()) == (["parameters.a.b.interval"], ["parameters.NAME.interval"])


def test_a_file_without_a_section_fails():
    with pytest.raises(AssertionError, match="no section for absent.json"):
        documented("absent.json", SECTION)


@pytest.mark.parametrize("name", ["yield_locus.json", "calibration.json"])
def test_docs_outputs_md_documents_each_key_once(name):
    paths = [key.path for key in documented(name)]
    assert paths and len(paths) == len(set(paths))


def test_a_yield_locus_of_two_seeds_has_the_documented_keys():
    seeds = [SeedLocus(40e3, 18e3 + 500 * i, (10e3, 25e3), (9e3 + 300 * i, 15e3), seed=i)
             for i in range(2)]
    assert_documented(json.loads(json.dumps(evaluate_yield_locus(seeds).to_json())),
                      "yield_locus.json")

