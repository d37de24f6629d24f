"""Numerical faults: NaN or infinite inputs to eval, a user's ODE that blows up, a division by zero in a plant
expression. Each ends the individual concerned as a failure with its reason; the GA never picks it as best;
nothing crashes (library: values or GfsError; CLI: one line)."""

from __future__ import annotations

import json

import numpy as np
import pytest
from typer.testing import CliRunner

from gfstool.cli.main import app
from gfstool.experiment import load_experiment
from gfstool.fis import compile_fis, evaluate
from gfstool.fis.fast import evaluate_fast
from gfstool.ga.engine import GeneticAlgorithm
from gfstool.io import load_fis
from gfstool.sim.lockstep import NONFINITE, REASONS
from gfstool.spec.ga import GaSpec

runner = CliRunner()
DIV0 = "plant.derivatives.omega=(K * i - b * omega - T_load) / (J - J)"  # dc_motor: omega' = x / 0
BLOWUP = "plant.derivatives.theta=omega + 1e3 * theta ** 3"               # finite-time blow-up
NAN_ABOVE_12V = "plant.derivatives.i=(V - R * i - K * omega) / L + 0 * sqrt(12 - abs(V))"  # NaN once |V| > 12


# ------------------------------------------------------------------------------------------------- eval
@pytest.mark.parametrize("evaluator", [evaluate, evaluate_fast], ids=["numpy", "fast"])
def test_eval_nan_input_gives_nan_and_inf_input_is_the_range_end(repo, evaluator):
    spec = load_fis(repo / "specs/cart_fis.yaml").spec  # clip_inputs: true, x2 in [0, 101], v2 in [-6, 6]
    c = compile_fis(spec)
    x = np.array([[np.nan, 0.0], [50.0, np.nan], [np.inf, 0.0], [101.0, 0.0], [50.0, -np.inf], [50.0, -6.0],
                  [50.0, 1.0]])
    y = evaluator(c, None, x)[:, 0]
    assert np.isnan(y[:2]).all()  # not the no-rule default (0 N), which a controller would apply silently
    assert y[2] == y[3] and y[4] == y[5]  # +-inf is clipped to the range end like any far value
    assert y[6] == evaluator(c, None, x[6:])[0, 0]  # other rows are untouched


@pytest.mark.parametrize("values", [["nan", "0"], ["0", "inf"], ["-inf", "1"]])
def test_cli_eval_refuses_non_finite_values(repo, values):
    r = runner.invoke(app, ["eval", str(repo / "specs/cart_fis.yaml"), "--", *values])
    assert r.exit_code == 2 and r.stderr == "error: input values must be finite numbers\n"


@pytest.mark.parametrize("cell", ["nan", "inf", "-Infinity", "1e999"])
def test_cli_eval_csv_names_the_row_of_a_non_finite_value(repo, tmp_path, cell):
    p = tmp_path / "pts.csv"
    p.write_text(f"x2,v2\n1,2\n\n3,{cell}\n")
    r = runner.invoke(app, ["eval", str(repo / "specs/cart_fis.yaml"), "--csv", str(p)])
    assert r.exit_code == 2
    assert r.stderr.startswith(f"error: {p}:4: inputs must be finite numbers") and r.stderr.count("\n") == 1


# ------------------------------------------------------------------------------- case: ode (lockstep)
def _ode(repo, *overrides):
    # an integrator (the example ships the exact hold, which needs the plant affine and finite)
    exp = load_experiment(str(repo / "examples/dc_motor.yaml"), ["sim.method=rk4", *overrides])
    case = exp.load_case()
    return case, case.problem()


@pytest.mark.parametrize("override", [DIV0, BLOWUP], ids=["division-by-zero", "blow-up"])
def test_ode_fault_ends_every_scenario_with_its_reason(repo, override):
    case, _ = _ode(repo, override, "sim.horizon=0.05")
    report = case.simulate()
    assert report.data["cost"] is None  # +inf, null in JSON
    for name, sc in report.data["scenarios"].items():
        assert sc["failed"] and sc["failure"].startswith(REASONS[NONFINITE] + " at t = "), (name, sc)
    assert any(n.startswith("failed: nominal: non-finite state at t = ") for n in report.notes)


def test_ode_faulty_individuals_cost_inf_and_are_never_the_best(repo):
    """ku scales the output: a loud controller drives |V| past 12 V, where the user's plant is NaN."""
    _, prob = _ode(repo, NAN_ABOVE_12V, "sim.horizon=0.05")
    names = list(prob.space.names)
    x0 = prob.initial()[0]
    X = np.repeat(x0[None], 4, axis=0)
    X[:, names.index("ku")] = [0.25, 1.5, 0.3, 1.5]
    run = prob.run(X)
    cost = run.cost
    assert np.isfinite(cost[[0, 2]]).all() and np.isinf(cost[[1, 3]]).all(), cost
    reasons = run.loop.reason.reshape(4, -1)
    assert (reasons[[1, 3]] == NONFINITE).all() and (reasons[[0, 2]] == 0).all()
    ga = GeneticAlgorithm(prob.space, GaSpec.model_validate({"population": 4, "termination": {"generations": 1}}),
                          repair=prob.repair, initial=X, seed=0)
    ga.tell(prob.evaluate(ga.ask())["cost"])
    assert ga.best_cost == cost[[0, 2]].min() and ga.history[-1].failed == 2
    assert ga.best_x[names.index("ku")] in (0.25, 0.3)


def test_ode_tune_where_every_individual_fails_ends_with_one_line(repo, tmp_path):
    out = tmp_path / "run"
    r = runner.invoke(app, ["tune", str(repo / "examples/dc_motor.yaml"), "--set", "sim.method=rk4", "--set", DIV0,
                            "--set", "sim.horizon=0.01",
                            "--generations", "1", "--population", "4", "-o", str(out)])
    assert r.exit_code == 1, r.output
    err = [ln for ln in r.stderr.splitlines() if ln.startswith("error:")]
    assert err == [f"error: {out}: every individual failed (non-finite state 7) in 2 generation(s), 7 evaluations: "
                   f"no best FIS; failures per generation are in {out}/history.csv (column failed)"]
    assert "Traceback" not in r.output
    rows = (out / "history.csv").read_text().splitlines()
    assert rows[0].endswith(",failed") and [row.split(",")[-1] for row in rows[1:]] == ["4", "4"]
    # 4 + 3 evaluations (the elite is not re-evaluated), each counted once under its reason
    failures = json.loads((out / "run.json").read_text())["failures"]
    assert failures == {"total": {"non-finite state": 7},
                        "per_generation": [{"non-finite state": 4}, {"non-finite state": 3}]}


# ------------------------------------------------------------------------------------------------- F-4
def test_f4_overflowing_plant_is_diverged_not_a_crash(repo):
    exp = load_experiment(str(repo / "specs/f4.yaml"), ["settings.horizon=3", "settings.engine=numpy",
                                                        "conditions.approach.tf.num=[1e308, 1e308, 1]"])
    case = exp.load_case()
    prob = case.problem()
    X = prob.initial()[:1]
    res = prob.simulate(np.repeat(X, 2, axis=0))
    assert res.diverged.shape[0] == 2 and res.diverged[:, 0].all()  # the approach condition, both individuals
    assert not np.isfinite(prob.evaluate(X)["cost"]).any()


# --------------------------------------------------------------------------------------- cart kernel
@pytest.mark.slow
def test_cart_kernel_division_by_zero_is_a_failed_individual(repo):
    """The cart's numba kernel path (exact hold and tail off: they need an affine plant, which x / 0 is not)."""
    exp = load_experiment(str(repo / "specs/cart.yaml"), [
        "plant.derivatives.v2=K / m2 * (x1 - x2) + F / (m2 - m2)", "sim.exact_hold=false", "sim.tail=none"])
    prob = exp.load_case().problem()
    X = np.repeat(prob.initial()[:1], 3, axis=0)
    m = prob.metrics(X)
    assert m["failed"].all() and np.isinf(m["J"]).all(), m["status"]
    cost = prob.evaluate(X)["cost"]
    assert np.isinf(cost).all()
    ga = GeneticAlgorithm(prob.space, GaSpec.model_validate({"population": 3, "termination": {"generations": 1}}),
                          repair=prob.repair, initial=X, seed=0)
    n = ga.ask().shape[0]
    ga.tell(np.resize(cost, n))
    assert ga.best_x is None and ga.history[-1].failed == n
