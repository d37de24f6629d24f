"""case: ode -- spec errors name the field, the lockstep loop against scipy, metrics, failures, a seeded tune
of examples/dc_motor.yaml, simulate --json, plots."""

from __future__ import annotations

import copy
import json
import math

import numpy as np
import pytest
import yaml
from scipy.integrate import solve_ivp
from typer.testing import CliRunner

from gfstool.cases.ode.model import OdeLoop
from gfstool.cases.ode.study import load_case
from gfstool.cli.main import app
from gfstool.errors import SimulationError, SpecError
from gfstool.experiment import load_experiment
from gfstool.fis.compiled import compile_fis
from gfstool.sim.lockstep import BOUND, NONFINITE, lockstep, n_steps_of
from gfstool.spec.base import validate
from gfstool.spec.fis import FisSpec

DC = "examples/dc_motor.yaml"
HAND_COST = 1.0564144  # examples/dc_motor.yaml (exact hold), hand-written FIS, scales 1 (examples/README.md);
#   rk4 at dt 0.1 ms gave 1.0563850, 2.9e-5 off the solve_ivp reference (tests/sim/test_ode_exact.py)


@pytest.fixture
def dc(repo):
    return str(repo / DC)


def _case(path, *overrides):
    return load_experiment(path, list(overrides)).load_case()


def _write(tmp_path, data, name="spec.yaml"):
    p = tmp_path / name
    p.write_text(yaml.safe_dump(data, sort_keys=False))
    return str(p)


def _raw(dc):
    with open(dc) as fh:
        return yaml.safe_load(fh)


# ------------------------------------------------------------------------------------ spec errors


@pytest.mark.parametrize("override, field, words", [
    ("controller.inputs.e=r - thet", "controller.inputs.e", "unknown name 'thet'"),
    ("controller.inputs.x=theta", "controller.inputs.x", "not an input of the FIS"),
    ("controller.outputs.W=u", "controller.outputs.W", "not a plant input"),
    ("controller.outputs.V=ku * Gu * uu", "controller.outputs.V", "unknown name 'uu'"),
    ("controller.gains.theta=1", "controller.gains.theta", "plant state"),
    ("controller.gains.r=1", "controller.gains.r", "reserved"),
    ("cost.terms.iea=1", "cost.terms.iea", "unknown metric 'iea'"),
    ("cost.terms.iae=-1", "cost.terms.iae", ">= 0"),
    ("cost.bounds.w=3", "cost.bounds.w", "unknown state 'w'"),
    ("cost.output=theta +", "cost.output", "syntax error"),
    ("cost.aggregate=median", "cost.aggregate", "'mean', 'max' or 'sum'"),
    ("scenarios.heavy.params.JJ=1", "scenarios.heavy.params.JJ", "unknown plant param 'JJ'"),
    ("scenarios.heavy.initial.q=1", "scenarios.heavy.initial.q", "unknown state 'q'"),
    ("reference.signal=sin(t)", "reference", "exactly one of step"),
    ("reference.step=amp", "reference.step", "unknown name 'amp'"),
    ("sim.method=rk5", "sim.method", "'rk4', 'euler'"),
    ("sim.dt=0", "sim.dt", "greater than 0"),
    ("sim.exact_hold=true", "sim.exact_hold", "is for case: cart"),
    ("sim.method=zoh", "sim.control_dt", "use method: dop853 with control_dt"),
    ("genome.scales.kz=[0.5, 2]", "genome.scales.kz", "not used by any controller"),
    ("plant.derivatives.i=(V - R * i) / LL", "plant.derivatives.i", "unknown name 'LL'"),
    ("ga.population=1", "ga.population", ""),
    ("bogus=1", "bogus", "unknown key 'bogus'"),
])
def test_spec_errors_name_the_field(dc, override, field, words):
    with pytest.raises(SpecError) as ei:
        _case(dc, override)
    msg = str(ei.value)
    assert field in msg, msg
    assert words in msg, msg


def test_spec_errors_carry_the_yaml_line(tmp_path, dc):
    data = _raw(dc)
    data["controller"]["inputs"]["de"] = "-kd * Gd * omga"
    path = _write(tmp_path, data)
    with pytest.raises(SpecError) as ei:
        _case(path)
    first = str(ei.value).splitlines()[0]
    line = next(i + 1 for i, t in enumerate(open(path).read().splitlines()) if "omga" in t)
    assert first.startswith(f"{path}:{line}: controller.inputs.de:"), first


def test_missing_wiring_is_named(tmp_path, dc):
    data = _raw(dc)
    del data["controller"]["inputs"]["de"]
    with pytest.raises(SpecError, match=r"controller\.inputs: no expression for FIS input\(s\) \['de'\]"):
        _case(_write(tmp_path, data))
    data = _raw(dc)
    data["controller"]["outputs"] = {}
    with pytest.raises(SpecError, match=r"controller\.outputs: no expression for plant input\(s\) \['V'\]"):
        _case(_write(tmp_path, data))


def test_steps_must_divide_the_horizon(dc):
    with pytest.raises(SpecError, match=r"sim\.t_end = 0\.40005 is not a whole number of sim\.dt"):
        _case(dc, "sim.method=rk4", "sim.horizon=0.40005")
    with pytest.raises(SpecError, match=r"sim\.control_dt = 0\.00015 is not a whole number of sim\.dt"):
        _case(dc, "sim.method=rk4", "sim.control_dt=0.00015")
    with pytest.raises(SpecError, match=r"sim\.t_end = 0\.40005 is not a whole number of sim\.control_dt"):
        _case(dc, "sim.horizon=0.40005")  # as shipped (exact): the horizon is a whole number of samples


def test_genome_errors_name_the_term(tmp_path, dc):
    data = _raw(dc)
    data["genome"]["terms"]["e.Q"] = [0, 1, 2]
    with pytest.raises(SpecError, match=r"genome\.terms\.e\.Q: .*'Q'"):
        _case(_write(tmp_path, data))


def test_no_genome_simulates_but_cannot_tune(dc):
    with pytest.raises(SpecError, match=r"controller\.inputs\.e: .*unknown name 'ke'"):
        _case(dc, "genome=null")  # the scales are the genome's names
    case = _case(dc, "genome=null", "controller.inputs.e=Ge * (r - theta)", "controller.inputs.de=-Gd * omega",
                 "controller.outputs.V=Gu * u")
    assert case.simulate().data["cost"] == pytest.approx(HAND_COST, rel=1e-6)
    with pytest.raises(SpecError, match="genome"):
        case.problem()


# -------------------------------------------------------------------------- lockstep vs solve_ivp

# x'' = -c x' + g u on a mass with damping, u = kp e + kd de from a one-rule Sugeno FIS whose output is
# linear over its whole range (a gain), e = r - x, de = -v.
A_C, A_G, KP, KD = 2.0, 3.0, 4.0, 1.5
GAIN_FIS = {
    "name": "gain", "type": "sugeno", "defuzzification": "wtaver",
    "inputs": [{"name": "e", "range": [-100, 100], "terms": [{"name": "all", "trap": [-100, -100, 100, 100]}]},
               {"name": "de", "range": [-100, 100], "terms": [{"name": "all", "trap": [-100, -100, 100, 100]}]}],
    "outputs": [{"name": "u", "range": [-1000, 1000], "terms": [{"name": "lin", "linear": [KP, KD, 0.0]}]}],
    "rules": {"grid": {"u": ["lin"]}},
}


def _linear_spec(**sim):
    return {
        "case": "ode", "name": "linear",
        "plant": {"type": "ode", "states": ["x", "v"], "inputs": ["F"],
                  "params": {"c": A_C, "g": A_G, "F_max": 1e9},
                  "derivatives": {"x": "v", "v": "-c * v + g * F"}, "saturation": {"F": ["-F_max", "F_max"]},
                  "initial": {"x": 0.2, "v": -0.1}},
        "fis": GAIN_FIS,
        "controller": {"inputs": {"e": "r - x", "de": "-v"}, "outputs": {"F": "u"}},
        "reference": {"step": 1.0},
        "sim": {"method": "rk4", "dt": 1e-3, "horizon": 3.0, **sim},
        "cost": {"output": "x", "terms": {"iae": 1.0}},
    }


def _loop(tmp_path, data):
    return load_case(load_experiment(_write(tmp_path, data)))


def _scipy(F_max, t_eval, x0=(0.2, -0.1)):
    def f(t, z):
        u = np.clip(KP * (1.0 - z[0]) - KD * z[1], -F_max, F_max)
        return [z[1], -A_C * z[1] + A_G * u]
    return solve_ivp(f, (0, t_eval[-1]), x0, method="DOP853", rtol=1e-12, atol=1e-12, t_eval=t_eval)


def test_gain_fis_is_linear(tmp_path):
    fis = compile_fis(validate(FisSpec, GAIN_FIS))
    from gfstool.fis.fast import evaluate_fast

    x = np.array([[0.3, -2.0], [-5.0, 7.0], [0.0, 0.0]])
    assert np.allclose(evaluate_fast(fis, None, x)[:, 0], KP * x[:, 0] + KD * x[:, 1], atol=1e-12)


def test_rk4_matches_solve_ivp_on_a_linear_loop(tmp_path):
    """RK4 at dt = 1 ms with the FIS in every stage vs DOP853 at 1e-12: states agree to 1e-9 (RK4's global
    error here is ~1e-11). The IAE is a state of the integrated system (RK4 too, its error O(dt^4)): within
    1e-9 of the exact integral, where the old trapezoidal rule on the 1 ms grid (gfstool.sim.lockstep's
    Tracker) is 8e-9 off."""
    case = _loop(tmp_path, _linear_spec())
    run = case.run_fis(None, record=3001)
    t = run.loop.t
    assert t.shape == (3001,)
    ref = _scipy(1e9, t)
    assert np.max(np.abs(run.loop.X[:, 0, :] - ref.y.T)) < 1e-9
    fine = solve_ivp(lambda s, z: [*_scipy_rhs(z), abs(1.0 - z[0])], (0, 3.0), [0.2, -0.1, 0.0],
                     method="DOP853", rtol=1e-12, atol=1e-12)
    exact = fine.y[2, -1]
    assert run.metrics["iae"][0, 0] == pytest.approx(exact, abs=1e-9)
    e = np.abs(1.0 - ref.y[0])
    trapezoid = float(np.sum(0.5 * (e[1:] + e[:-1]) * np.diff(t)))
    assert abs(trapezoid - exact) > 5 * abs(run.metrics["iae"][0, 0] - exact)
    # the numpy loop (sim.method rk4 there too) keeps the trapezoidal rule: its old value
    old = OdeLoop(case.spec, engine="numpy").run(*_hand(case), record=3001)
    assert old.metrics["iae"][0, 0] == pytest.approx(trapezoid, abs=1e-9)
    assert np.max(np.abs(old.loop.X - run.loop.X)) < 1e-12


def _scipy_rhs(z, F_max=1e9):
    u = np.clip(KP * (1.0 - z[0]) - KD * z[1], -F_max, F_max)
    return [z[1], -A_C * z[1] + A_G * u]


def test_lockstep_with_saturation_matches_solve_ivp(tmp_path):
    """A saturating actuator (|F| <= 1) makes the loop piecewise linear; RK4 across the kinks is still within
    1e-6 of DOP853 at dt = 1 ms."""
    data = _linear_spec()
    data["plant"]["params"]["F_max"] = 1.0
    run = _loop(tmp_path, data).run_fis(None, record=3001)
    assert np.max(np.abs(run.loop.U[:, 0, 0])) == pytest.approx(1.0)
    ref = _scipy(1.0, run.loop.t)
    assert np.max(np.abs(run.loop.X[:, 0, :] - ref.y.T)) < 1e-6


def test_lockstep_zero_order_hold_matches_piecewise_solve_ivp(tmp_path):
    """control_dt = 20 ms: u is computed at each sample and held; solve_ivp integrates each interval with
    that u held. Agreement 1e-8."""
    run = _loop(tmp_path, _linear_spec(control_dt=0.02)).run_fis(None, record=3001)
    z = np.array([0.2, -0.1])
    out = [z]
    for k in range(150):
        u = KP * (1.0 - z[0]) - KD * z[1]
        sol = solve_ivp(lambda s, y: [y[1], -A_C * y[1] + A_G * u], (0, 0.02), z, method="DOP853",
                        rtol=1e-12, atol=1e-12)
        z = sol.y[:, -1]
        out.append(z)
    X = run.loop.X[::20, 0, :]
    assert np.max(np.abs(X - np.array(out))) < 1e-8
    # the held control: constant between samples
    U = run.loop.U[:, 0, 0]
    assert np.all(U[1:20] == U[0]) and U[20] != U[0]


def test_euler_is_first_order(tmp_path):
    errs = []
    for dt in (2e-3, 1e-3):
        run = _loop(tmp_path, {**_linear_spec(), "sim": {"method": "euler", "dt": dt, "horizon": 1.0}}) \
            .run_fis(None, record=10_000)
        errs.append(np.max(np.abs(run.loop.X[-1, 0] - _scipy(1e9, np.array([0.0, 1.0])).y[:, -1])))
    assert 1.8 < errs[0] / errs[1] < 2.2


def test_lockstep_kernel_errors():
    with pytest.raises(SimulationError, match="whole number"):
        n_steps_of(1.0, 0.3)
    with pytest.raises(SimulationError, match="rk4 and euler"):
        lockstep(lambda t, X, U: X, lambda t, X: X, np.zeros((1, 1)), t_end=1, dt=0.1, method="rk45")


def test_lockstep_failure_is_marked_and_frozen():
    """x' = x (blows up), bound 10: the simulation is marked at the first step past the bound and frozen;
    a non-finite state is its own reason; a healthy neighbour is unaffected."""
    x0 = np.array([[1.0], [0.0], [1.0]])

    def rhs(t, X, U):
        return np.where(np.arange(3)[:, None] == 2, np.inf, X)

    res = lockstep(rhs, lambda t, X: np.zeros((3, 1)), x0, t_end=5.0, dt=0.01, bounds=[10.0])
    assert res.failed.tolist() == [True, False, True]
    assert res.reason[0] == BOUND and res.reason[2] == NONFINITE
    assert res.t_fail[0] == pytest.approx(math.log(10.0), abs=0.011)
    assert 9.8 < res.x_final[0, 0] <= 10.0  # frozen at the last state within the bound
    assert np.isfinite(res.x_final).all()


# --------------------------------------------------------------------------------- the DC motor


def test_dc_motor_hand_written_cost(dc):
    case = _case(dc)
    rep = case.simulate()
    assert rep.data["cost"] == pytest.approx(HAND_COST, rel=1e-6)
    nom = rep.data["scenarios"]["nominal"]
    assert 0.3 < nom["overshoot"] < 0.5 and nom["settled"] and not nom["failed"]
    assert rep.data["scales"] == {"ke": 1.0, "kd": 1.0, "ku": 1.0}


def test_failure_costs_inf_and_names_the_reason(dc):
    """Positive feedback runs away; at 100 rad/s the speed bound ends the run: cost +inf."""
    case = _case(dc, "controller.outputs.V=-ku * Gu * u", "cost.bounds.omega=100")
    rep = case.simulate()
    assert rep.data["cost"] is None
    nom = rep.data["scenarios"]["nominal"]
    assert nom["failed"] and nom["failure"].startswith("state bound exceeded at t = ")
    assert any("failed: nominal" in n for n in rep.notes)


def test_batch_rows_are_independent(dc):
    prob = _case(dc).problem()
    X = prob.space.sample(np.random.default_rng(3), 5)
    both = prob.evaluate(X)["cost"]
    alone = np.array([prob.evaluate(X[i:i + 1])["cost"][0] for i in range(5)])
    assert np.array_equal(both, alone)


def test_problem_pickles(dc):
    import pickle

    prob = _case(dc).problem()
    X = prob.initial()
    again = pickle.loads(pickle.dumps(prob))
    assert np.array_equal(again.evaluate(X)["cost"], prob.evaluate(X)["cost"])
    assert prob.evaluate(X)["cost"][0] == pytest.approx(HAND_COST, rel=1e-6)


def test_scenarios_differ_per_param_and_reference(tmp_path, dc):
    data = _raw(dc)
    data["scenarios"] = {"a": {}, "b": {"params": {"J": 1e-4}}, "c": {"reference": {"step": 0.5}},
                         "d": {"initial": {"theta": 1.0}}}
    rep = _case(_write(tmp_path, data)).simulate()
    sc = rep.data["scenarios"]
    assert sc["a"]["cost"] != sc["b"]["cost"]
    assert sc["c"]["max_abs.theta"] == pytest.approx(0.5 * sc["a"]["max_abs.theta"], rel=0.05)
    assert sc["d"]["iae"] == pytest.approx(0.0, abs=1e-12)  # starts at the reference, at rest
    assert rep.data["cost"] == pytest.approx(np.mean([s["cost"] for s in sc.values()]))


def test_python_plant_matches_the_ode_plant(tmp_path, dc):
    data = _raw(dc)
    data["sim"]["method"] = "rk4"  # a python plant has no expressions to prove affine: no exact hold
    py = copy.deepcopy(data)
    py["plant"] = {k: v for k, v in data["plant"].items() if k != "derivatives"}
    py["plant"]["type"] = "python"
    py["plant"]["function"] = "test_ode_case:dc_motor_rhs"
    a = _case(_write(tmp_path, data, "a.yaml"))
    b = _case(_write(tmp_path, py, "b.yaml")).simulate().data
    # the python plant runs on the numpy loop, as the ode plant can
    old = OdeLoop(a.spec, engine="numpy").run(*_hand(a), record=0)
    assert b["cost"] == pytest.approx(float(old.cost[0]), rel=1e-12)
    # and the compiled engine differs from the numpy loop only by the metrics' quadrature (trapezoidal rule
    # on the 0.1 ms grid there; the same RK4 states)
    assert b["cost"] == pytest.approx(a.simulate().data["cost"], rel=1e-6)


def _hand(case):
    fis = compile_fis(case.spec.fis)
    return fis, fis.params(1)


def dc_motor_rhs(t, X, U, p):
    theta, omega, i = X.T
    V = U[:, 0]
    return np.stack([omega, (p["K"] * i - p["b"] * omega - p["T_load"]) / p["J"],
                     (V - p["R"] * i - p["K"] * omega) / p["L"]], axis=1)


def test_short_seeded_tune_improves_and_is_deterministic(tmp_path, dc):
    from gfstool.tune import run_tune

    exp = load_experiment(dc)
    a = run_tune(exp, str(tmp_path / "a"), population=8, generations=3, seed=5)
    b = run_tune(exp, str(tmp_path / "b"), population=8, generations=3, seed=5)
    assert a.best_cost < 0.9 * HAND_COST  # the hand-written FIS is in generation 0
    assert a.best_cost == b.best_cost
    assert np.array_equal(a.ga.best_x, b.ga.best_x)
    assert [h.best for h in a.ga.history] == [h.best for h in b.ga.history]
    assert a.ga.history[0].best <= HAND_COST + 1e-12
    # best.fis (thesis notation + ode_scales header) simulates to the recorded best cost
    runner = CliRunner()
    r = runner.invoke(app, ["simulate", dc, "--fis", str(tmp_path / "a" / "best.fis"), "--json"])
    assert r.exit_code == 0, r.output
    data = json.loads(r.stdout)
    assert data["cost"] == pytest.approx(a.best_cost, rel=1e-12)
    assert set(data["scales"]) == {"ke", "kd", "ku"}
    rep = a.report  # run_tune's after-tune report (Case.after_tune of the best genome)
    assert rep.data["before"]["cost"] == pytest.approx(HAND_COST, rel=1e-6)
    assert rep.data["tuned"]["cost"] == pytest.approx(a.best_cost, rel=1e-12)
    assert rep.data["improvement"] > 0.1


def test_simulate_json_shape(dc):
    r = CliRunner().invoke(app, ["simulate", dc, "--json"])
    assert r.exit_code == 0, r.output
    data = json.loads(r.stdout)
    assert set(data) >= {"cost", "aggregate", "terms", "scenarios", "scales", "sim", "fis", "name", "case"}
    assert list(data["scenarios"]) == ["nominal", "heavy"]
    for sc in data["scenarios"].values():
        for k in ("iae", "ise", "itae", "overshoot", "settling_time", "settled", "final_error", "max_error",
                  "effort", "energy", "effort.V", "energy.V", "max_abs.theta", "max_abs.omega", "max_abs.i",
                  "failed", "cost"):
            assert k in sc, k
    assert data["terms"] == {"iae": 10.0, "overshoot": 1.0, "settling_time": 1.0, "effort": 0.001}
    assert data["sim"] == {"method": "exact", "dt": 1e-4, "horizon": 0.4, "control_dt": 1e-3}


def test_simulate_table_and_cli_errors(dc):
    runner = CliRunner()
    r = runner.invoke(app, ["simulate", dc])
    assert r.exit_code == 0 and "nominal" in r.stdout and "heavy" in r.stdout and "cost" in r.stdout
    r = runner.invoke(app, ["simulate", dc, "--controller", "pid"])
    assert r.exit_code == 2 and "error: --controller 'pid'" in r.stderr
    r = runner.invoke(app, ["simulate", dc, "--set", "cost.terms.foo=1"])
    assert r.exit_code == 2 and "cost.terms.foo: unknown metric 'foo'" in r.stderr


def test_plot_writes_responses_partitions(tmp_path, dc):
    case = _case(dc)
    paths = case.plot(str(tmp_path), fis=None, run_dir=None, formats=("png",))
    names = sorted(p.rsplit("/", 1)[1] for p in paths)
    assert names == ["partitions.png", "response_heavy.png", "response_nominal.png"]
    assert all((tmp_path / n).stat().st_size > 5000 for n in names)


def test_metrics_definitions_on_a_known_trajectory():
    """Tracker on y(t) = 1 - exp(-t) (+ a 10 % bump): IAE, ITAE, overshoot, settling time, effort."""
    from gfstool.sim.lockstep import Tracker

    dt, T = 1e-3, 5.0
    tr = Tracker(lambda t, X: X[:, 0], lambda t: np.ones(2), np.ones(2), np.full(2, 0.02), dt)
    for k in range(int(T / dt) + 1):
        t = k * dt
        y = np.array([1 - math.exp(-t), 1 - math.exp(-t) + 0.1 * t * math.exp(1 - t)])
        tr(t, y[:, None], np.full((2, 1), 2.0), np.ones(2, dtype=bool))
    m = tr.metrics(("y",), ("u",))
    assert m["iae"][0] == pytest.approx(1 - math.exp(-T), abs=1e-6)
    assert m["itae"][0] == pytest.approx(1 - (T + 1) * math.exp(-T), abs=1e-6)
    assert m["overshoot"][0] == 0.0 and m["overshoot"][1] > 0.0
    assert m["settling_time"][0] == pytest.approx(-math.log(0.02), abs=dt)
    assert m["effort"][0] == pytest.approx(2.0 * T) and m["energy.u"][0] == pytest.approx(4.0 * T)
    assert m["final_error"][0] == pytest.approx(math.exp(-T))


def test_cart_pole_example_simulates(repo):
    rep = _case(str(repo / "examples" / "cart_pole.yaml")).simulate()
    assert rep.data["cost"] == pytest.approx(8.67122, rel=1e-5)
    assert not any(s["failed"] for s in rep.data["scenarios"].values())


@pytest.mark.slow
def test_dc_motor_full_tune_reproduces_the_readme(tmp_path, dc):
    """examples/README.md: seed 1, 20 x 20 -> 0.336897 (the exact hold; rk4 at 0.1 ms found the same
    individual at 0.3368288, its J 6.8e-5 off the solve_ivp reference 0.3368969: docs/benchmarks.md)."""
    from gfstool.tune import run_tune

    res = run_tune(load_experiment(dc), str(tmp_path / "dc"))
    assert res.best_cost == pytest.approx(0.3368969, rel=1e-6)
    assert res.evaluations == 360
