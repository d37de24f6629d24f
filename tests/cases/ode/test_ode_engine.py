"""case: ode on the compiled engine (gfstool.sim.ode_engine): the adaptive integrators against solve_ivp at
1e-12, the sampled controller against interval-by-interval solve_ivp, zoh = dop853 with control_dt = dt,
failures, and the numpy loop (gfstool.sim.lockstep) reproduced by rk4."""

from __future__ import annotations

import math

import numpy as np
import pytest
import yaml
from scipy.integrate import solve_ivp

from gfstool.cases.ode.model import OdeLoop
from gfstool.cases.ode.study import load_case
from gfstool.errors import SpecError
from gfstool.experiment import load_experiment
from gfstool.fis.compiled import compile_fis
from gfstool.sim.ode_engine import BOUND

A_C, A_G, KP, KD = 2.0, 3.0, 4.0, 1.5
GAIN_FIS = {
    "name": "gain", "type": "sugeno", "defuzzification": "wtaver",
    "inputs": [{"name": "e", "range": [-100, 100], "terms": [{"name": "all", "trap": [-100, -100, 100, 100]}]},
               {"name": "de", "range": [-100, 100], "terms": [{"name": "all", "trap": [-100, -100, 100, 100]}]}],
    "outputs": [{"name": "u", "range": [-1000, 1000], "terms": [{"name": "lin", "linear": [KP, KD, 0.0]}]}],
    "rules": {"grid": {"u": ["lin"]}},
}


def _spec(**sim):
    return {
        "case": "ode", "name": "linear",
        "plant": {"type": "ode", "states": ["x", "v"], "inputs": ["F"], "params": {"c": A_C, "g": A_G},
                  "derivatives": {"x": "v", "v": "-c * v + g * F"}, "initial": {"x": 0.2, "v": -0.1}},
        "fis": GAIN_FIS,
        "controller": {"inputs": {"e": "r - x", "de": "-v"}, "outputs": {"F": "u"}},
        "reference": {"step": 1.0},
        "sim": {"method": "dop853", "horizon": 3.0, **sim},
        "cost": {"output": "x", "terms": {"iae": 1.0, "energy": 0.1}},
    }


def _case(tmp_path, data, name="s.yaml"):
    p = tmp_path / name
    p.write_text(yaml.safe_dump(data))
    return load_case(load_experiment(str(p)))


def _continuous_reference():
    def f(t, z):
        u = KP * (1.0 - z[0]) - KD * z[1]
        return [z[1], -A_C * z[1] + A_G * u, abs(1.0 - z[0]), u * u]
    return solve_ivp(f, (0, 3.0), [0.2, -0.1, 0.0, 0.0], method="DOP853", rtol=1e-12, atol=1e-12).y[:, -1]


@pytest.mark.parametrize("method, tol", [("dop853", 1e-8), ("rk45", 1e-6)])
def test_adaptive_controller_in_every_stage_matches_solve_ivp(tmp_path, method, tol):
    """The FIS in every stage of scipy's pair at 1e-10 against DOP853 at 1e-12: the end state, the IAE and
    the energy (both integrated as states) agree to the tolerance's order."""
    case = _case(tmp_path, _spec(method=method))
    run = case.run_fis(None)
    x, v, iae, energy = _continuous_reference()
    assert np.max(np.abs(run.loop.x_final[0] - [x, v])) < tol
    assert run.metrics["iae"][0, 0] == pytest.approx(iae, abs=tol)
    assert run.metrics["energy"][0, 0] == pytest.approx(energy, abs=tol * 100)
    assert not run.loop.failed[0]


def _held_reference(h):
    z = np.array([0.2, -0.1, 0.0])
    for k in range(int(round(3.0 / h))):
        u = KP * (1.0 - z[0]) - KD * z[1]
        z = solve_ivp(lambda s, y: [y[1], -A_C * y[1] + A_G * u, abs(1.0 - y[0])], (0, h), z, method="DOP853",
                      rtol=1e-12, atol=1e-12).y[:, -1]
    return z


def test_sampled_dop853_matches_piecewise_solve_ivp_and_zoh_is_the_same(tmp_path):
    """control_dt = 20 ms: the steps end on every sample; against solve_ivp per interval to 1e-8. method zoh
    with dt = 20 ms is the same loop (the two-cart spelling)."""
    run = _case(tmp_path, _spec(control_dt=0.02)).run_fis(None, record=151)
    ref = _held_reference(0.02)
    assert np.max(np.abs(run.loop.x_final[0] - ref[:2])) < 1e-8
    assert run.metrics["iae"][0, 0] == pytest.approx(ref[2], abs=1e-8)
    U = run.loop.U[:, 0, 0]
    assert run.loop.t.shape == (151,) and np.allclose(np.diff(run.loop.t), 0.02)
    assert np.all(np.diff(U)[:-1] != 0)  # one held value per recorded sample (the last row is t_end)
    zoh = _case(tmp_path, _spec(method="zoh", dt=0.02), "z.yaml").run_fis(None)
    assert zoh.cost[0] == run.cost[0]


def test_rk4_reproduces_the_numpy_loop_states(tmp_path):
    """The same RK4 steps as gfstool.sim.lockstep (the engine before): states to rounding; the IAE moves only
    by the quadrature (a state here, the trapezoidal rule on the grid there), which is the more accurate."""
    data = _spec(method="rk4", dt=1e-3)
    case = _case(tmp_path, data)
    fis = compile_fis(case.spec.fis)
    new = case.loop.run(fis, fis.params(1), record=3001)
    old = OdeLoop(case.spec, engine="numpy").run(fis, fis.params(1), record=3001)
    assert np.max(np.abs(new.loop.X - old.loop.X)) < 1e-12
    x, v, iae, _ = _continuous_reference()
    assert abs(new.metrics["iae"][0, 0] - iae) < abs(old.metrics["iae"][0, 0] - iae)


def test_a_bound_ends_the_run_at_its_time(tmp_path):
    """x' = x from 1 with |x| <= 10: the engine stops at x = 10, t = ln 10 (a step end: within one step)."""
    data = _spec(control_dt=0.01)
    data["plant"]["derivatives"] = {"x": "x + 0 * F", "v": "0 * v"}
    data["plant"]["initial"] = {"x": 1.0, "v": 0.0}
    data["cost"]["bounds"] = {"x": 10.0}
    run = _case(tmp_path, data).run_fis(None)
    assert run.loop.failed[0] and run.loop.reason[0] == BOUND
    assert run.loop.t_fail[0] == pytest.approx(math.log(10.0), abs=0.011)
    assert run.cost[0] == np.inf


def test_sim_schema_is_the_two_cart_one(tmp_path):
    """horizon: and t_end: are one field; both at once, or zoh with control_dt, are one-line errors."""
    data = _spec()
    data["sim"]["t_end"] = 3.0
    with pytest.raises(SpecError, match="t_end or horizon"):
        _case(tmp_path, data)
    data = _spec(method="zoh", dt=0.01, control_dt=0.02)
    with pytest.raises(SpecError, match="dop853 with control_dt"):
        _case(tmp_path, data)
