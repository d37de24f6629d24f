"""Memory: a Problem's bytes_per_individual and a memory budget split a population into chunks (same result);
a generation's peak RSS is reported in the summary, the final table and run.json."""

from __future__ import annotations

import json

import numpy as np
import pytest
from typer.testing import CliRunner

from gfstool.cli.main import app
from gfstool.experiment import CASES, load_experiment
from gfstool.ga.executor import (ProcessExecutor, SerialExecutor, bytes_per_individual, measured_call,
                                 plan_rows, rows_for_budget)
from gfstool.tune import run_tune

MIB = 2 ** 20
runner = CliRunner()

import toycase  # noqa: E402  (tests/ is on sys.path under pytest's rootdir conftest)


class BigToyProblem(toycase.ToyProblem):
    """The toy problem, declaring that one individual needs 300 MiB; records the size of every chunk."""

    bytes_per_individual = 300 * MIB

    def __init__(self, sleep: float = 0.0):
        super().__init__(sleep)
        self.calls: list[int] = []

    def evaluate(self, X):
        self.calls.append(len(X))
        return super().evaluate(X)


class BigToyCase(toycase.ToyCase):
    def problem(self):
        return BigToyProblem()


def load_case(exp):  # this module doubles as the "bigtoy" case (registered below)
    return BigToyCase(exp)


def _rows_fn(X):
    return {"cost": X[:, 0] ** 2 + X[:, 1], "second": X[:, 1] * 3.0}


@pytest.fixture(autouse=True)
def cases(toy_case, monkeypatch):
    monkeypatch.setitem(CASES, "bigtoy", "test_memory")


def _spec(tmp_path, case="toy"):
    p = tmp_path / f"{case}.yaml"
    p.write_text(f"case: {case}\nname: {case}\nga:\n  seed: 7\n  termination: {{generations: 6}}\n")
    return p


def test_rows_for_budget_and_plan():
    assert rows_for_budget(None, 1024) is None
    assert rows_for_budget(300 * MIB, None) is None
    assert rows_for_budget(300 * MIB, 1024) == 3           # 3 x 300 MiB <= 1 GiB < 4 x 300 MiB
    assert rows_for_budget(300 * MIB, 1024, concurrent=2) == 1
    assert rows_for_budget(2048 * MIB, 1024) == 1          # one individual over budget: one at a time
    assert plan_rows(20, 1, 3) == [(0, 3), (3, 6), (6, 9), (9, 11), (11, 14), (14, 17), (17, 20)]
    assert plan_rows(20, 2, None) == [(0, 10), (10, 20)]
    assert all(b - a <= 3 for a, b in plan_rows(1000, 2, 3))
    assert bytes_per_individual(BigToyProblem()) == 300 * MIB
    assert bytes_per_individual(toycase.ToyProblem()) is None


def test_chunked_executors_equal_unchunked():
    X = np.random.default_rng(0).uniform(size=(23, 2))
    whole = SerialExecutor().map_chunks(_rows_fn, X)
    ser = SerialExecutor(max_rows=4)
    got = ser.map_chunks(_rows_fn, X)
    assert ser.last_chunks == 6
    for k in whole:
        np.testing.assert_array_equal(got[k], whole[k])
    assert ser.last_peak_rss_mb > 1
    with ProcessExecutor(2) as ex:
        ex.max_rows = 5
        got = ex.map_chunks(_rows_fn, X)
        assert ex.last_chunks == 5 and ex.last_peak_rss_mb > 1
    for k in whole:
        np.testing.assert_array_equal(got[k], whole[k])


def test_peak_rss_sees_an_allocation():
    def alloc(X):
        a = np.ones((len(X), 200 * MIB // 8 // len(X)))  # 200 MiB, touched
        return {"cost": a[:, :1].sum(axis=1)}

    _, small, kind = measured_call(_rows_fn, np.zeros((4, 2)))
    _, big, _ = measured_call(alloc, np.zeros((4, 2)))
    assert big - small > 150 * MIB
    if kind == "vmhwm":  # the peak was reset: a later small call does not see the earlier 200 MiB
        _, again, _ = measured_call(_rows_fn, np.zeros((4, 2)))
        assert again < big - 150 * MIB


def test_problem_over_budget_is_chunked_same_result(tmp_path):
    """A population that would not fit in the budget is evaluated in chunks; the tune's result is unchanged."""
    big = run_tune(load_experiment(str(_spec(tmp_path, "bigtoy"))), str(tmp_path / "big"))
    small = run_tune(load_experiment(str(_spec(tmp_path, "toy"))), str(tmp_path / "small"))
    calls = big.problem.calls[:-1]  # the last call is the best individual's metrics
    assert max(calls) == 3 and len(calls) > 7  # 1 GiB / 300 MiB: chunks of 3 rows; generation 0 alone is 7 chunks
    assert big.memory["max_rows"] == 3 and big.memory["bytes_per_individual"] == 300 * MIB
    assert small.memory["max_rows"] is None
    assert big.best_cost == small.best_cost
    np.testing.assert_array_equal(big.ga.population, small.ga.population)
    def body(d):  # best.fis without the header lines that name the spec file
        return [ln for ln in (tmp_path / d / "best.fis").read_text().splitlines() if "yaml" not in ln]

    assert body("big") == body("small")
    assert [r.best for r in big.ga.history] == [r.best for r in small.ga.history]
    # a larger budget: fewer, larger chunks, same result
    bigger = run_tune(load_experiment(str(_spec(tmp_path, "bigtoy"))), str(tmp_path / "bigger"),
                      memory_budget_mb=4096)
    assert bigger.memory["max_rows"] == 13 and bigger.problem.calls[:2] == [10, 10]  # 20 rows: 2 chunks
    assert bigger.best_cost == big.best_cost


def test_run_json_and_summary_report_peak_rss(tmp_path):
    spec = _spec(tmp_path)
    r = runner.invoke(app, ["tune", str(spec), "--out", str(tmp_path / "r"), "--json", "--memory-budget", "512"])
    assert r.exit_code == 0, r.output
    summary = json.loads(r.stdout)
    assert summary["peak_rss_mb"] > 1 and summary["memory_budget_mb"] == 512
    info = json.loads((tmp_path / "r/run.json").read_text())
    mem = info["memory"]
    assert info["peak_rss_mb"] == mem["peak_rss_mb"] == summary["peak_rss_mb"]
    assert len(mem["peak_rss_mb_per_generation"]) == 7  # generation 0 and 6 bred generations
    assert mem["peak_rss_mb"] == max(mem["peak_rss_mb_per_generation"])
    assert mem["peak_rss_kind"] in ("vmhwm", "ru_maxrss")
    table = runner.invoke(app, ["tune", str(spec), "--out", str(tmp_path / "t")])
    assert table.exit_code == 0 and "peak_rss_mb" in table.stdout


def test_resume_keeps_budget_and_per_generation_peaks(tmp_path):
    spec = _spec(tmp_path, "bigtoy")

    def stop(ga):
        if ga.generation == 3:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        run_tune(load_experiment(str(spec)), str(tmp_path / "r"), memory_budget_mb=2048, on_generation=stop)
    info = json.loads((tmp_path / "r/run.json").read_text())
    assert info["status"] == "interrupted" and len(info["memory"]["peak_rss_mb_per_generation"]) == 3
    again = run_tune(None, str(tmp_path / "r"), resume=True)
    assert again.memory["memory_budget_mb"] == 2048 and again.memory["max_rows"] == 6
    assert max(again.problem.calls) == 6
    assert len(again.memory["peak_rss_mb_per_generation"]) == len(again.ga.history) == 7
    straight = run_tune(load_experiment(str(spec)), str(tmp_path / "s"))
    assert again.best_cost == straight.best_cost


def test_bad_budget_is_an_error(tmp_path):
    r = runner.invoke(app, ["tune", str(_spec(tmp_path)), "--out", str(tmp_path / "x"), "--memory-budget", "0"])
    assert r.exit_code != 0 and "memory" in r.output.lower()
