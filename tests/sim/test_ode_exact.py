"""gfstool.sim.ode_exact (``sim.method: exact``): the exact zero-order hold against an independent reference
(solve_ivp DOP853 at 1e-12, interval by interval, the FIS by the numpy evaluator), its tables against scipy's
matrix exponential, and what a spec may not ask of it."""

from __future__ import annotations

import copy

import numpy as np
import pytest
import yaml
from scipy.integrate import solve_ivp
from scipy.linalg import expm as scipy_expm
from scipy.optimize import brentq, minimize_scalar

from gfstool.cases.ode.model import OdeLoop
from gfstool.errors import SpecError
from gfstool.experiment import load_experiment
from gfstool.fis import evaluate
from gfstool.fis.compiled import compile_fis
from gfstool.sim import ode_exact as oe

DC = "examples/dc_motor.yaml"


def _data(repo, **sim):
    with open(repo / DC) as fh:
        data = yaml.safe_load(fh)
    data["sim"] = {**data["sim"], "method": "exact", **sim}
    return data


def _loop(tmp_path, data):
    p = tmp_path / "spec.yaml"
    p.write_text(yaml.safe_dump(data, sort_keys=False))
    return OdeLoop(load_experiment(str(p)).load_case().spec)


def test_tables_are_scipys_exponential_and_taylor_rows():
    A = np.array([[0.0, 1.0, 0.0], [0.0, -0.2, 1000.0], [0.0, -50.0, -2000.0]])
    M = oe.substeps([A], 1e-3)
    assert M == 3  # ||A||_inf T = 2.05: the smallest M with h ||A|| <= 1
    T = oe.tables(A, np.array([[0.0], [0.0], [1000.0]]), np.zeros(3), np.array([1.0, 0.0, 0.0]), 1e-3, M)
    h = 1e-3 / 3
    Mu = np.zeros((6, 6))
    Mu[:3, :3], Mu[:3, 3:] = A, np.eye(3)
    E = scipy_expm(Mu * h)
    np.testing.assert_allclose(T.phi, E[:3, :3], rtol=1e-13, atol=1e-15)
    np.testing.assert_allclose(T.gam, E[:3, 3:], rtol=1e-13, atol=1e-19)
    # the Taylor polynomial at s = h is the exponential (remainder < 1.4e-19 relative)
    x, v = np.array([0.3, -20.0, 4.0]), np.array([0.0, -3.0, 7000.0])
    xs = sum(h ** k * (T.kx[k] @ x + T.lx[k] @ v) for k in range(oe.DEGREE + 1))
    np.testing.assert_allclose(xs, T.phi @ x + T.gam @ v, rtol=1e-13)
    np.testing.assert_allclose(T.ky, T.kx[:, 0, :])


def reference(loop, fis, scales):
    """The dc_motor loop sampled at control_dt, solve_ivp DOP853 rtol = atol = 1e-12 per interval; IAE as an
    integrated state; the peak refined by bounded minimisation and the last band crossing by brentq on each
    interval's dense output; max |i| likewise."""
    spec = loop.spec
    g = spec.controller.gains
    dt_c, T, band = spec.sim.control_dt, loop.t_end, spec.cost.band
    c = compile_fis(spec.fis)
    out = []
    for s in range(len(loop.scenarios)):
        p = loop.PS[s]
        rhs = loop.plant.rhs_numpy

        def f(t, z, V):
            dx = rhs(t, z[None, :3], np.array([[V]]), p)[0]
            return [*dx, abs(1.0 - z[0])]
        z = np.zeros(4)
        peak, t_out, imax, effort = -np.inf, 0.0, 0.0, 0.0
        for k in range(int(round(T / dt_c))):
            xin = np.clip([[scales["ke"] * g["Ge"] * (1.0 - z[0]), -scales["kd"] * g["Gd"] * z[1]]], -1, 1)
            V = float(np.clip(scales["ku"] * g["Gu"] * evaluate(c, None, xin)[0, 0], loop.u_lo[s, 0],
                              loop.u_hi[s, 0]))
            effort += abs(V) * dt_c
            sol = solve_ivp(f, (k * dt_c, (k + 1) * dt_c), z, method="DOP853", rtol=1e-12, atol=1e-12,
                            args=(V,), dense_output=True)
            ts = np.linspace(sol.t[0], sol.t[-1], 41)
            Z = sol.sol(ts)
            for row, sign, cur in ((0, 1.0, peak), (2, 1.0, imax), (2, -1.0, imax)):
                j = int(np.argmax(sign * Z[row]))
                r = minimize_scalar(lambda q: -sign * sol.sol(q)[row], bounds=(ts[max(j - 1, 0)], ts[min(j + 1, 40)]),
                                    method="bounded", options={"xatol": 1e-13})
                best = max(sign * Z[row, j], -r.fun)
                if row == 0:
                    peak = max(peak, best)
                else:
                    imax = max(imax, best)
            outside = np.abs(1.0 - Z[0]) > band
            for q in range(40):
                if outside[q] and not outside[q + 1]:
                    t_out = brentq(lambda s_: abs(1.0 - sol.sol(s_)[0]) - band, ts[q], ts[q + 1], xtol=1e-14)
            if outside[-1]:
                t_out = sol.t[-1]
            z = sol.y[:, -1]
        out.append({"iae": z[3], "overshoot": max(peak - 1.0, 0.0), "settling_time": t_out, "effort": effort,
                    "max_abs.i": imax})
    return out


@pytest.mark.parametrize("scales", [{"ke": 1.0, "kd": 1.0, "ku": 1.0}, {"ke": 0.7365, "kd": 3.2881, "ku": 1.4434}])
def test_exact_hold_matches_the_reference(repo, tmp_path, scales):
    """Tolerances: the reference's own error. DOP853 at 1e-12 over 400 intervals leaves ~1e-10 in the states
    and in int |e| (whose kink at each zero of e costs the step control a little more, measured 1.5e-9); the
    peak and the crossings are refined on its dense output (error ~1e-10 / slope). The exact hold's own
    error is rounding (its Taylor remainder is below 1.4e-19)."""
    loop = _loop(tmp_path, _data(repo))
    c = compile_fis(loop.spec.fis)
    run = loop.run(c, c.params(1), {k: np.array([v]) for k, v in scales.items()})
    ref = reference(loop, loop.spec.fis, scales)
    tol = {"iae": 1e-8, "overshoot": 1e-9, "settling_time": 1e-9, "effort": 1e-11, "max_abs.i": 1e-8}
    for s, want in enumerate(ref):
        for k, v in want.items():
            assert run.metrics[k][0, s] == pytest.approx(v, abs=tol[k]), (s, k)
    j_ref = np.mean([sum(w * m[k] for k, w in loop.spec.cost.terms.items()) for m in ref])
    assert float(run.cost[0]) == pytest.approx(j_ref, abs=2e-8)
    assert run.metrics["settled"][0].tolist() == [1.0, 1.0]


def test_exact_agrees_with_dop853_on_every_metric(repo, tmp_path):
    """dop853 at rtol = atol = 1e-10 with the same 1 kHz controller: the two agree to dop853's error."""
    data = _data(repo)
    loop_x = _loop(tmp_path, data)
    loop_d = _loop(tmp_path, {**data, "sim": {**data["sim"], "method": "dop853"}})
    c = compile_fis(loop_x.spec.fis)
    mx, md = loop_x.run(c, c.params(1)).metrics, loop_d.run(c, c.params(1)).metrics
    for k in ("iae", "ise", "itae", "overshoot", "settling_time", "final_error", "max_error", "effort", "energy"):
        np.testing.assert_allclose(mx[k], md[k], rtol=2e-6, atol=1e-7, err_msg=k)
    for k in ("max_abs.theta", "max_abs.omega", "max_abs.i"):  # dop853's cubic Hermite monitor (test below)
        np.testing.assert_allclose(mx[k], md[k], rtol=1e-5, err_msg=k)


def test_a_bound_ends_the_run_as_it_does_on_dop853(repo, tmp_path):
    data = _data(repo)
    data["cost"]["bounds"] = {"i": 5.8}  # the heavy scenario's current peaks at 6.06 A, the nominal at 5.56 A
    loop = _loop(tmp_path, data)
    c = compile_fis(loop.spec.fis)
    run = loop.run(c, c.params(1))
    assert run.loop.failed.tolist() == [False, True]
    assert np.isinf(run.cost[0])
    dop = _loop(tmp_path, {**data, "sim": {**data["sim"], "method": "dop853"}}).run(c, c.params(1))
    assert dop.loop.failed.tolist() == [False, True]
    assert run.loop.t_fail[1] == pytest.approx(dop.loop.t_fail[1], abs=2e-4)


def test_the_example_ships_exact_and_runs_rk4_one_set_away(repo):
    case = load_experiment(str(repo / DC)).load_case()
    assert case.spec.sim.method == "exact"  # as shipped
    rep = case.simulate()
    assert "exact hold" in " ".join(rep.notes)
    rk4 = load_experiment(str(repo / DC), ["sim.method=rk4"]).load_case()
    assert rk4.spec.sim.method == "rk4" and rk4.spec.sim.dt == 1e-4


@pytest.mark.parametrize("edit, words", [
    (lambda d: d["plant"]["derivatives"].update(omega="(K * i - b * omega * abs(omega)) / J"),
     "not affine: plant.derivatives.omega"),
    (lambda d: d["cost"].update(output="theta ** 2"), "not affine: cost.output"),
    (lambda d: d["sim"].pop("control_dt"), "control_dt"),
    (lambda d: d.update(reference={"signal": "sin(t)"}), "step references"),
    (lambda d: d.update(reference={"step": 1.0, "at": 0.0105}), "control grid"),
    (lambda d: d["sim"].update(horizon=0.4005), "whole number"),
])
def test_exact_refuses_what_it_cannot_hold(repo, tmp_path, edit, words):
    data = copy.deepcopy(_data(repo))
    edit(data)
    with pytest.raises(SpecError, match=words.replace("(", r"\(")):
        _loop(tmp_path, data)


def test_a_non_finite_plant_is_one_line_naming_the_scenario(repo):
    """omega' = x / (J - J) is affine in its structure but infinite: no exponential of it (was a ValueError
    from the sub-step count); an integrator reports the failing state instead (tests/sim/test_numerical_faults)."""
    from typer.testing import CliRunner

    from gfstool.cli.main import app

    r = CliRunner().invoke(app, ["simulate", str(repo / DC), "--set",
                                 "plant.derivatives.omega=(K * i - b * omega - T_load) / (J - J)"])
    assert r.exit_code != 0 and "Traceback" not in r.output
    err = [ln for ln in r.output.splitlines() if ln.startswith("error:")]
    assert len(err) == 1 and "not finite in scenario 'nominal'" in err[0] and "rk4" in err[0], r.output


@pytest.mark.parametrize("example", ["dc_motor_pid", "dc_motor_fuzzy_pid"])
def test_pid_and_fuzzy_pid_controllers_hold_exactly(repo, example):
    """The sampled pid / fuzzy_pid (ode_kernel.sample) on the exact hold: every scenario's metrics equal
    dop853's at 1e-10 with the same controller to dop853's error. The examples' load steps on at t_load (a
    time-varying plant, refused by exact); here the load is on from t = 0 for both methods."""
    path = str(repo / "examples" / f"{example}.yaml")
    with pytest.raises(SpecError, match="not affine: plant.derivatives.omega"):
        load_experiment(path, ["sim.method=exact"]).load_case()
    runs = {}
    for m in ("exact", "dop853"):
        case = load_experiment(path, [f"sim.method={m}", "plant.derivatives.omega=(K * i - b * omega - T_load) / J"]
                               ).load_case()
        runs[m] = case.run_fis(None, {n: 1.0 for n in case.spec.scale_names})
    for k in ("iae", "overshoot", "settling_time", "effort", "final_error"):
        np.testing.assert_allclose(runs["exact"].metrics[k], runs["dop853"].metrics[k], rtol=1e-6, atol=1e-7,
                                   err_msg=k)
    # dop853 watches |i| at 8 points of each step's cubic Hermite interpolant: its max misses the peak or
    # overshoots it by the interpolant's error, h^4/384 |d4i/dt4| ~ 5e-5 A for the 0.5 ms current at its
    # steps (measured 1.5e-6 to 5.6e-6 relative); the exact hold's max is checked against solve_ivp's dense
    # output in test_exact_hold_matches_the_reference
    np.testing.assert_allclose(runs["exact"].metrics["max_abs.i"], runs["dop853"].metrics["max_abs.i"], rtol=1e-5)
    assert float(runs["exact"].cost[0]) == pytest.approx(float(runs["dop853"].cost[0]), rel=1e-6)


def test_cart_pole_is_refused_for_exact(repo):
    with pytest.raises(SpecError, match="not affine: plant.derivatives"):
        load_experiment(str(repo / "examples/cart_pole.yaml"), ["sim.method=exact"]).load_case()
