"""The case: f4 module through the CLI and the runner: simulate --json, tune + after_tune, sweep, plot, errors."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from typer.testing import CliRunner

from gfstool.cases.f4 import default_spec_path, load_f4
from gfstool.cases.f4.study import F4Problem, F4StudyCase, parse_sweep, region_end, sweep_plants
from gfstool.cli.main import app
from gfstool.errors import SpecError
from gfstool.experiment import load_experiment
from gfstool.tune import run_tune

runner = CliRunner()
SPEC = str(default_spec_path())
METRICS = ["Ts", "Tr", "Tp", "Mp", "FV"]
# a short pid_ga GA keeps the CLI tests fast
FAST_PID = ["--set", "controllers.pid_ga.generations=3", "--set", "controllers.pid_ga.population=8"]


def run(*args):
    return runner.invoke(app, [str(a) for a in args])


def test_simulate_json_shape_and_root_locus_numbers():
    r = run("simulate", SPEC, "--controller", "root_locus", "--json")
    assert r.exit_code == 0, r.output
    doc = json.loads(r.stdout)
    assert set(doc) == {"controller", "conditions"} and doc["controller"] == "root_locus"
    assert list(doc["conditions"]) == ["approach", "degraded", "subsonic", "supersonic"]
    for row in doc["conditions"].values():
        assert list(row) == METRICS
    a, d = doc["conditions"]["approach"], doc["conditions"]["degraded"]
    # thesis-notes: approach ~ 23.5 / 1.08 / 3.4 / 1.096 / 0.615, degraded ~ 25.7 / 1.15 / 3.60 / 1.425 / 0.766
    assert [a[k] for k in METRICS] == pytest.approx([23.5, 1.08, 3.402, 1.097, 0.615], abs=0.01)
    assert [d[k] for k in METRICS] == pytest.approx([25.69, 1.149, 3.600, 1.426, 0.766], abs=0.01)


def test_simulate_table_and_default_controller():
    r = run("simulate", SPEC, "--controller", "pid_bossert")
    assert r.exit_code == 0 and "7.839" in r.stdout and "7.08" in r.stdout  # ours beside the thesis's
    r = run("simulate", SPEC, "--json")
    assert r.exit_code == 0 and json.loads(r.stdout)["controller"] == "fuzzy_pid"


def test_cli_errors_are_one_line():
    for args, msg in (
        (("--controller", "nope"), "unknown controller 'nope'; known: root_locus, pid_bossert, pid_ga, fuzzy_pid"),
        (("--sweep", "degradation"), "expected PARAM=LO:HI:N"),
        (("--sweep", "degradation=0:1"), "expected PARAM=LO:HI:N"),
        (("--sweep", "degradation=a:1:3"), "LO and HI must be numbers"),
        (("--sweep", "mach=0:1:3"), "unknown parameter 'mach'; known: degradation"),
        (("--set", "cost=nope"), "cost: unknown cost 'nope'"),
    ):
        r = run("simulate", SPEC, *args)
        assert r.exit_code != 0
        lines = r.stderr.strip().splitlines()
        assert len(lines) == 1 and lines[0].startswith("error: ") and msg in lines[0], r.stderr
        assert "Traceback" not in r.output


def test_parse_sweep_and_region_end():
    name, v = parse_sweep("degradation=0:1.5:31")
    assert name == "degradation" and v.size == 31 and v[-1] == 1.5 and v[10] == pytest.approx(0.5)
    for bad in ("degradation=0:1:0", "degradation=0:inf:3", "degradation=0:1:2:3", "=0:1:3"):
        with pytest.raises(SpecError):
            parse_sweep(bad)
    vals = np.array([0.0, 0.5, 1.0, 1.5])
    assert region_end(vals, np.array([True, True, False, True])) == 0.5
    assert region_end(vals, np.array([True] * 4)) == 1.5
    assert region_end(vals, np.array([False, True, True, True])) is None


def test_sweep_plants_interpolate_the_coefficients():
    sp = load_f4(default_spec_path())
    pl = sweep_plants(sp, np.array([0.0, 1.0, 2.0]))
    a, d = sp.conditions["approach"].tf, sp.conditions["degraded"].tf
    p0, p1, p2 = pl.values()
    np.testing.assert_allclose(p0.tf.den, a.den)
    np.testing.assert_allclose(p1.tf.num, d.num)
    np.testing.assert_allclose(p1.tf.den, d.den)
    np.testing.assert_allclose(p2.tf.den, 2 * np.array(d.den) - np.array(a.den))  # linear extrapolation


def test_sweep_cli(tmp_path):
    r = run("simulate", SPEC, "--sweep", "degradation=0:3:7", "--controller", "pid_bossert", "-o", tmp_path, "--json")
    assert r.exit_code == 0, r.output
    doc = json.loads(r.stdout)["sweep"]
    assert doc["param"] == "degradation" and doc["values"] == pytest.approx([0, 0.5, 1, 1.5, 2, 2.5, 3])
    res = doc["controllers"]["pid_bossert"]
    assert list(res) == ["Ts", "stable", "region_end", "criterion", "horizon"]
    assert res["stable"][0] and res["stable"][2]  # approach and 50 % degraded are stable
    # the region is contiguous from d = 0 and ends at the last stable value
    end = res["region_end"]
    k = doc["values"].index(end)
    assert all(res["stable"][: k + 1]) and (k == 6 or not res["stable"][k + 1])
    assert (tmp_path / "sweep_degradation.png").stat().st_size > 0
    assert (tmp_path / "sweep_degradation.svg").exists()


def test_seeded_tune_is_deterministic_and_beats_the_initial(tmp_path):
    exp = load_experiment(SPEC, ["ga.thesis=true"])  # the thesis GA: 3 generations of 10 beat the template
    a = run_tune(exp, str(tmp_path / "a"), seed=7, generations=3, population=10)
    b = run_tune(exp, str(tmp_path / "b"), seed=7, generations=3, population=10)
    assert a.best_cost == b.best_cost
    np.testing.assert_array_equal(a.ga.best_x, b.ga.best_x)
    assert [h.best for h in a.ga.history] == [h.best for h in b.ga.history]
    assert (tmp_path / "a" / "best.fis").read_text() == (tmp_path / "b" / "best.fis").read_text()
    prob = a.problem
    init = prob.evaluate(prob.initial())["cost"][0]
    assert math.isfinite(init) and a.best_cost < init
    # the problem travels to worker processes
    import pickle

    p2 = pickle.loads(pickle.dumps(prob))
    np.testing.assert_array_equal(p2.evaluate(a.ga.best_x[None])["cost"], [a.best_cost])


def test_tune_cli_after_tune_report(tmp_path):
    out = tmp_path / "run"
    r = run("tune", SPEC, "--generations", "2", "--population", "8", "--cost", "modified", "-o", out, "--json",
            *FAST_PID)
    assert r.exit_code == 0, r.output
    doc = json.loads(r.stdout)
    rep = doc["report"]
    assert rep["cost"] == "modified"
    assert list(rep["controllers"]) == ["fuzzy_pid", "pid_ga", "pid_bossert", "root_locus"]
    for res in rep["controllers"].values():
        assert list(res) == ["approach", "degraded", "subsonic", "supersonic"]
    assert [c["what"] for c in rep["targets"]["checks"]] == ["approach Mp <= 1.05", "approach Ts <= 5 s"]
    assert len(rep["pid_ga_gains"]) == 3
    # the held-out report: in --json and in run.json, the same
    val = rep["heldout"]
    assert val["conditions"] == ["degraded", "subsonic", "supersonic"] and val["cost_name"] == "modified"
    assert set(val["aggregates"]["cost"]) == {"mean", "worst", "cvar"}
    assert json.loads((out / "run.json").read_text())["heldout"] == val
    # the tuned FIS simulates and plots from its run directory
    fis = out / "best.fis"
    assert "cost: modified" in fis.read_text()
    r = run("simulate", "--fis", fis, "--json")
    assert r.exit_code == 0, r.output
    assert json.loads(r.stdout)["conditions"]["approach"] == pytest.approx(rep["controllers"]["fuzzy_pid"]["approach"])
    r = run("plot", out, "--format", "png", "--set", "controllers.pid_ga.generations=2")
    assert r.exit_code == 0, r.output
    names = {p.split("/")[-1] for p in r.stdout.split()}
    assert {"step_root_locus.png", "step_pid_bossert.png", "step_pid_ga.png", "step_fuzzy_pid.png",
            "fuzzy_pid_gains.png", "fuzzy_pid_partitions.png", "history_best.png"} <= names


def thesis_spec():
    """The shipped spec on the thesis's path (``--set ga.thesis=true``: its GA, approach only, no FV band)."""
    return load_experiment(SPEC, ["ga.thesis=true"]).load_case().spec


def test_problem_contract():
    prob = F4Problem(thesis_spec())
    X = prob.repair(prob.space.sample(np.random.default_rng(0), 5))
    res = prob.evaluate(X)
    assert set(res) == {"cost", "Ts", "Tr", "Tp", "Mp", "FV", "overshoot", "failure.diverged"}
    assert all(v.shape == (5,) for v in res.values())
    ok = np.isfinite(res["cost"])
    assert not np.any((res["failure.diverged"] > 0) & ok)  # a diverged individual never has a finite cost
    np.testing.assert_array_equal(res["cost"][ok], res["Ts"][ok])  # the original cost is Ts
    assert prob.to_fis_spec(X[0]).name == "f4_fuzzy_pid"
    assert prob.fis_header(X[0])["scaling"]["outputs"] == {"Kp": 20.0, "Ki": 5.0, "Kd": 10.0}


@pytest.mark.slow
@pytest.mark.parametrize("cost", ["original", "modified"])
def test_default_tune_meets_the_targets(tmp_path, cost):
    """The thesis GA's full run (20 x 50, seed 3, ``--set ga.thesis=true``): the issue's targets for both costs."""
    exp = load_experiment(SPEC, [f"cost={cost}", "ga.thesis=true"])
    res = run_tune(exp, str(tmp_path / cost))
    assert res.wall_s < 30
    study = res.case
    fz = study.metrics("fuzzy_pid", res.problem.to_fis_spec(res.ga.best_x))
    t = F4StudyCase.targets(fz, cost)
    assert t["met"], t


def test_simulate_says_which_fis_and_flags_a_peak_at_the_horizon():
    """Without --fis the table is the spec's untuned FIS (said); a Tp equal to the horizon is the last sample of
    a response still rising (said, per condition), cross-checked with the JSON's own numbers."""
    r = CliRunner().invoke(app, ["simulate", str(default_spec_path()), "--json"])
    assert r.exit_code == 0, r.output
    doc = json.loads(r.stdout)
    conds = doc["report"]["conditions"] if "report" in doc else doc["conditions"]
    late = [c for c, row in conds.items() if row["Tp"] is not None and row["Tp"] >= 15.0 - 0.003]
    r = CliRunner().invoke(app, ["simulate", str(default_spec_path())], env={"COLUMNS": "200"})
    assert r.exit_code == 0, r.output
    assert "fuzzy_pid: the spec's own FIS (untuned)" in r.stdout
    assert late and f"Tp = the horizon ({', '.join(late)})" in r.stdout
