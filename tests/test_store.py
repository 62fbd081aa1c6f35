import json
import math

import numpy as np

from yadecal.sim.store import (
    RESULT_FILE,
    STORE_DIR,
    RunStore,
    StoreKind,
    json_safe,
    write_json_atomic,
)


def stored(store: RunStore, kind: StoreKind, key: str, result: dict | None) -> None:
    directory = store.fresh_directory(kind, key)
    if result is not None:
        write_json_atomic(directory / RESULT_FILE, result)


def test_json_safe_makes_strict_json_of_numpy_and_non_finite_values():
    data = {"a": (1.0, math.nan), "b": [np.float64(2.5), np.int64(3), np.bool_(True)],
            "c": {"d": np.float32("inf"), "e": "text", "f": None}}
    safe = json_safe(data)
    assert safe == {"a": [1.0, None], "b": [2.5, 3, True], "c": {"d": None, "e": "text",
                                                                   "f": None}}
    assert type(safe["b"][1]) is int and type(safe["b"][2]) is bool
    json.dumps(safe, allow_nan=False)


def test_results_lists_every_readable_result_of_a_kind_in_key_order(tmp_path):
    store = RunStore(tmp_path / "runs")
    stored(store, StoreKind.TESTS, "b", {"status": "ok"})
    stored(store, StoreKind.TESTS, "a", {"status": "timeout", "reusable": False})
    stored(store, StoreKind.TESTS, "c", None)  # a run still going: no result yet
    stored(store, StoreKind.SAMPLES, "s", {"status": "ok"})
    (store.directory(StoreKind.TESTS, "d")).mkdir()
    (store.directory(StoreKind.TESTS, "d") / RESULT_FILE).write_text("{cut sh")
    found = store.results(StoreKind.TESTS)
    assert [(d.name, r["status"]) for d, r in found] == [("a", "timeout"), ("b", "ok")]
    assert found[0][0] == store.directory(StoreKind.TESTS, "a")
    assert [d.name for d, _ in store.results(StoreKind.SAMPLES)] == ["s"]
    assert RunStore(tmp_path / "nothing").results(StoreKind.TESTS) == []


def test_of_output_is_the_output_directorys_run_store(tmp_path):
    assert RunStore.of_output(tmp_path).root == tmp_path / STORE_DIR
