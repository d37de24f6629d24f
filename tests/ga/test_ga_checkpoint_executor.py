"""Checkpoints (atomic, exact round trip, clear errors) and executors (process == serial)."""

from __future__ import annotations

import json
import os

import numpy as np
import pytest

from gfstool.errors import RunDirError, SimulationError
from gfstool.ga import GeneSpace, GeneticAlgorithm, ProcessExecutor, SerialExecutor, make_executor
from gfstool.ga.checkpoint import from_jsonable, load_checkpoint, save_checkpoint, to_jsonable
from gfstool.ga.executor import split_rows
from gfstool.spec.ga import GaSpec


def test_exact_round_trip_with_nonfinite(tmp_path):
    rng = np.random.default_rng(0)
    a = rng.standard_normal((7, 3)) * 10.0 ** rng.integers(-300, 300, (7, 3))
    a[0, 0], a[1, 1], a[2, 2] = np.nan, np.inf, -np.inf
    state = {"a": a, "i": np.arange(4, dtype=np.int64), "b": np.array([True, False]), "x": 0.1 + 0.2,
             "inf": float("inf"), "none": None, "big": 2**100, "nested": [{"s": "t", "f": np.float64(1 / 3)}],
             "empty": np.empty((0, 5))}
    p = save_checkpoint(tmp_path / "ck.json", state)
    json.loads(p.read_text())  # strict JSON: no NaN/Infinity literals
    assert "NaN" not in p.read_text() and "Infinity" not in p.read_text()
    back = load_checkpoint(p)
    np.testing.assert_array_equal(back["a"], a)  # exact, NaN in the same place
    assert back["a"].dtype == np.float64 and back["i"].dtype == np.int64 and back["b"].dtype == bool
    assert back["x"] == 0.1 + 0.2 and back["inf"] == float("inf") and back["none"] is None
    assert back["big"] == 2**100 and back["nested"][0]["f"] == 1 / 3 and back["empty"].shape == (0, 5)


def test_save_replaces_atomically_and_leaves_no_temp(tmp_path):
    p = tmp_path / "ck.json"
    save_checkpoint(p, {"v": 1})
    save_checkpoint(p, {"v": 2})
    assert load_checkpoint(p)["v"] == 2
    assert os.listdir(tmp_path) == ["ck.json"]
    with pytest.raises(RunDirError, match="cannot serialize"):
        save_checkpoint(p, {"v": object()})
    assert load_checkpoint(p)["v"] == 2 and os.listdir(tmp_path) == ["ck.json"]


def test_load_errors_name_the_path(tmp_path):
    missing = tmp_path / "nope.json"
    with pytest.raises(RunDirError, match=f"{missing}: checkpoint not found"):
        load_checkpoint(missing)
    bad = tmp_path / "bad.json"
    bad.write_text('{"population": [1, 2')  # truncated
    with pytest.raises(RunDirError, match=f"{bad}: corrupt checkpoint"):
        load_checkpoint(bad)
    bad.write_text("[1, 2]")
    with pytest.raises(RunDirError, match="top level"):
        load_checkpoint(bad)
    with pytest.raises(RunDirError, match="cannot write"):
        save_checkpoint(tmp_path / "no" / "dir" / "ck.json", {})


def test_jsonable_inverse():
    obj = {"t": (1, 2.5), "f": float("-inf")}
    assert from_jsonable(to_jsonable(obj)) == {"t": [1, 2.5], "f": float("-inf")}


# --------------------------------------------------------------------------------------------- executors
def rowwise(X):
    """Module level so worker processes can import it."""
    return np.sin(X).sum(axis=1) + X[:, 0] ** 3


def rowwise_dict(X):
    return {"cost": rowwise(X), "peak": X.max(axis=1), "pid_free": np.arange(X.shape[0]) * 0.0 + X[:, -1]}


def wrong_shape(X):
    return np.zeros(X.shape[0] + 1)


def test_split_rows():
    assert split_rows(10, 3) == [(0, 3), (3, 7), (7, 10)]
    assert split_rows(2, 5) == [(0, 1), (1, 2)]
    assert split_rows(7, 1) == [(0, 7)]


def test_serial_chunking_matches_whole():
    X = np.random.default_rng(1).standard_normal((23, 4))
    np.testing.assert_array_equal(SerialExecutor(chunk_size=5).map_chunks(rowwise, X), rowwise(X))
    out = SerialExecutor(chunk_size=7).map_chunks(rowwise_dict, X)
    assert set(out) == {"cost", "peak", "pid_free"}
    np.testing.assert_array_equal(out["peak"], X.max(axis=1))


def test_process_equals_serial():
    X = np.random.default_rng(2).standard_normal((37, 5))
    with ProcessExecutor(3) as ex:
        a = ex.map_chunks(rowwise, X)
        d = ex.map_chunks(rowwise_dict, X)
        e = ex.map_chunks(rowwise, X[:0])
        # the engine gives the same run through either executor
        s = GaSpec(population=12, termination={"generations": 4}, seed=3)
        space = GeneSpace(np.full(5, -2.0), np.full(5, 2.0))
        ga_p = GeneticAlgorithm(space, s).run(rowwise_dict, executor=ex)
        with pytest.raises(SimulationError, match=r"shape \(13,\), expected \(12,\)"):
            ex.map_chunks(wrong_shape, X)
    np.testing.assert_array_equal(a, SerialExecutor().map_chunks(rowwise, X))
    sd = SerialExecutor().map_chunks(rowwise_dict, X)
    for k in sd:
        np.testing.assert_array_equal(d[k], sd[k])
    assert e.shape == (0,)
    ga_s = GeneticAlgorithm(space, s).run(rowwise_dict, executor=SerialExecutor())
    np.testing.assert_array_equal(ga_p.population, ga_s.population)
    assert ga_p.best_cost == ga_s.best_cost


def test_result_validation():
    ex = SerialExecutor()
    with pytest.raises(SimulationError, match="without a 'cost' key"):
        ex.map_chunks(lambda X: {"J": X[:, 0]}, np.zeros((3, 2)))
    with pytest.raises(SimulationError, match="'cost' has shape"):
        ex.map_chunks(lambda X: {"cost": X}, np.zeros((3, 2)))


def test_make_executor():
    assert isinstance(make_executor(None), SerialExecutor) and isinstance(make_executor(1), SerialExecutor)
    ex = make_executor(2)
    assert isinstance(ex, ProcessExecutor) and ex.workers == 2
    with pytest.raises(SimulationError, match="workers must be >= 1"):
        ProcessExecutor(0)
