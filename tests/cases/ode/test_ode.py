"""ODE plant specs, the generated numba right-hand side, and the fast closed loop against exact solutions."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from gfstool.errors import SimulationError, SpecError
from gfstool.fis import compile_fis
from gfstool.plants.ode import OdePlantSpec, PythonPlantSpec, compile_plant
from gfstool.sim import kernel as kn
from gfstool.sim.closed_loop import Monitor, SimSpec, Wiring, simulate
from gfstool.sim.reference import simulate_reference
from gfstool.spec.base import validate
from gfstool.spec.fis import FisSpec
from gfstool.spec.yamlload import loads_yaml

CART = {
    "type": "ode", "states": ["x1", "x2", "v1", "v2"], "inputs": ["F"],
    "params": {"m1": 1.0, "m2": 2.0, "K": 250.0, "F_max": 1.0},
    "derivatives": {"x1": "v1", "x2": "v2", "v1": "K / m1 * (x2 - x1)", "v2": "K / m2 * (x1 - x2) + F / m2"},
    "saturation": {"F": ["-F_max", "F_max"]},
}


def _const_fis(value: float, n_in: int = 1) -> FisSpec:
    """A Sugeno FIS whose output is ``value`` everywhere (one rule, constant consequent)."""
    return FisSpec.model_validate({
        "type": "sugeno", "defuzzification": "wtaver",
        "inputs": [{"name": f"s{i}", "range": [-1e9, 1e9], "terms": [{"name": "A", "trap": [-1e9, -1e9, 1e9, 1e9]}]}
                   for i in range(n_in)],
        "outputs": [{"name": "u", "range": [-10, 10], "terms": [{"name": "C", "constant": [value]}]}],
        "rules": {"grid": ["C"]},
    })


def test_cart_plant_compiles_and_matches_numpy():
    plant = compile_plant(OdePlantSpec.model_validate(CART))
    assert plant.states == ("x1", "x2", "v1", "v2") and plant.autonomous
    assert plant.u_lo.tolist() == [-1.0] and plant.u_hi.tolist() == [1.0]
    assert "K" not in plant.source and "p[2]" in plant.source  # generated from the tree, names renamed
    rng = np.random.default_rng(1)
    for _ in range(20):
        x, u = rng.normal(size=4), rng.normal(size=1)
        dx = np.empty(4)
        plant.rhs_numba(0.0, x, u, plant.params, dx)
        ref = plant.rhs_numpy(0.0, x[None], u[None], plant.params)[0]
        np.testing.assert_allclose(dx, ref, rtol=1e-15, atol=0)
        assert dx[3] == pytest.approx(250 / 2 * (x[0] - x[1]) + u[0] / 2)


@settings(max_examples=60, deadline=None)
@given(st.lists(st.floats(-50, 50), min_size=3, max_size=3), st.floats(0, 10))
def test_generated_rhs_equals_expression_semantics(vals, t):
    spec = OdePlantSpec.model_validate({
        "states": ["a", "b"], "inputs": ["u"], "params": {"k": 1.5},
        "derivatives": {"a": "where(a > b, -k * a, sin(b) * u) + t", "b": "max(a, u) - abs(b) ** 0.5 / (1 + a ** 2)"},
    })
    plant = compile_plant(spec)
    assert not plant.autonomous
    x, u = np.array(vals[:2]), np.array(vals[2:])
    dx = np.empty(2)
    plant.rhs_numba(t, x, u, plant.params, dx)
    np.testing.assert_allclose(dx, plant.rhs_numpy(t, x[None], u[None], plant.params)[0], rtol=1e-13, atol=1e-13)


@pytest.mark.parametrize("change, message", [
    ({"derivatives": {**CART["derivatives"], "v2": "K / m3 * x1"}}, "unknown name 'm3'"),
    ({"derivatives": {"x1": "v1"}}, "no derivative for state"),
    ({"states": ["x1", "x1"]}, "duplicate state name"),
    ({"states": ["t", "x2", "v1", "v2"]}, "reserved"),
    ({"saturation": {"G": [-1, 1]}}, "unknown input 'G'"),
    ({"derivatives": {**CART["derivatives"], "v1": "__import__('os')"}}, "not allowed"),
    ({"params": {**CART["params"], "F": 2.0}}, "both"),
])
def test_spec_errors(change, message):
    with pytest.raises(SpecError, match=message):
        validate(OdePlantSpec, {**CART, **change})


def test_spec_error_names_yaml_line():
    text = "\n".join([
        "type: ode", "states: [x]", "inputs: [u]", "params: {k: 1}", "derivatives:", "  x: k * y + u"])
    data, lines = loads_yaml(text, "plant.yaml")
    with pytest.raises(SpecError, match=r"plant.yaml:6: derivatives.x: .*unknown name 'y'"):
        validate(OdePlantSpec, data, lines)


def test_with_params_recomputes_saturation_and_initial():
    spec = OdePlantSpec.model_validate({**CART, "initial": {"x2": "F_max * 3"}})
    plant = compile_plant(spec).with_params(F_max=2.0, m1=4.0)
    assert plant.u_hi[0] == 2.0 and plant.x0[1] == 6.0 and plant.param("m1") == 4.0
    with pytest.raises(SpecError, match="no param"):
        plant.with_params(nope=1.0)


def test_constant_input_gives_exact_ramp():
    """x' = u with the FIS output u = 0.75 (saturated at 0.5): x(t) = 0.5 t, every method (9 s)."""
    plant = compile_plant(OdePlantSpec.model_validate(
        {"states": ["x"], "inputs": ["u"], "derivatives": {"x": "u"}, "saturation": {"u": [-0.5, 0.5]}}))
    fis = compile_fis(_const_fis(0.75))
    wiring = Wiring.by_name(fis, plant, inputs={"s0": "x"})
    for method in ("dop853", "rk45", "rk4", "zoh"):
        r = simulate(fis, fis.params(2), plant, SimSpec(method=method, t_end=9.0, dt=0.1), wiring,
                     Monitor(track=0, target=4.0, band=1.0))
        assert r.status.tolist() == [kn.ST_OK] * 2
        np.testing.assert_allclose(r.x_final[:, 0], 4.5, rtol=1e-12)
        np.testing.assert_allclose(r.effort[:, 0], 4.5, rtol=1e-12)
        # |4 - 0.5 t| <= 1 from t = 6 on: the last time outside the band is the crossing at 6 s
        np.testing.assert_allclose(r.t_out, 6.0, atol=1e-9)


def test_stop_limit_and_rest():
    plant = compile_plant(OdePlantSpec.model_validate(
        {"states": ["x"], "inputs": ["u"], "derivatives": {"x": "u"}}))
    moving = compile_fis(_const_fis(1.0))
    w = Wiring.by_name(moving, plant, inputs={"s0": "x"})
    r = simulate(moving, moving.params(1), plant, SimSpec(t_end=100.0), w, Monitor(stop_idx=(0,), stop_limit=30.0))
    assert r.status[0] == kn.ST_BREACH and r.x_max[0, 0] > 30.0 and r.t_stop[0] < 100
    still = compile_fis(_const_fis(0.0))
    r = simulate(still, still.params(1), plant, SimSpec(t_end=100.0), w, Monitor(track=0, target=10.0, band=1.0))
    assert r.status[0] == kn.ST_REST and r.nstep[0] == 0
    assert r.t_out[0] == 100.0  # never settles: t_f is the horizon


def cubic_rhs(t, X, U, params):
    """A python plant: x' = -k x^3 + u (batched protocol)."""
    return -params["k"] * X ** 3 + U


def test_python_plant_reference_path():
    spec = PythonPlantSpec.model_validate({"type": "python", "function": "test_ode:cubic_rhs", "states": ["x"],
                                           "inputs": ["u"], "params": {"k": 1.0}, "initial": {"x": 2}})
    plant = compile_plant(spec)
    fis = compile_fis(_const_fis(0.0))
    w = Wiring.by_name(fis, plant, inputs={"s0": "x"})
    sim = SimSpec(t_end=3.0, rtol=1e-10, atol=1e-12)
    r = simulate_reference(fis, fis.params(1), plant, sim, w)
    exact = 2.0 / np.sqrt(1 + 2 * 4.0 * 3.0)  # x' = -x^3, x0 = 2
    assert r.x_final[0, 0] == pytest.approx(exact, rel=1e-8)
    with pytest.raises(SimulationError, match="python"):
        simulate(fis, fis.params(1), plant, sim, w)
    with pytest.raises(SpecError, match="cannot be imported"):
        compile_plant(spec.model_copy(update={"function": "no_such_module:f"}))
