"""Linear plants: spec validation, exact ZOH discretization, padding, actuator limits."""

from __future__ import annotations

import control as ct
import numpy as np
import pytest
from pydantic import ValidationError

from gfstool.cases.f4 import default_spec_path, load_f4
from gfstool.errors import SpecError
from gfstool.plants.linear import LinearPlantSpec, compile_linear, continuous_poles

APPROACH = {"num": [3361, 1357, 102.2], "den": [230.6, 2508, 2161, 1406, 63.04, 32.01]}


def _run(plant, u_seq):
    """Drive all conditions (P=1) with the same input sequence; return y (S, T)."""
    x = plant.initial_state(1)
    out = []
    for u in u_seq:
        x, y = plant.step(x, np.full((1, plant.n_conditions), u))
        out.append(y[0])
    return np.array(out).T


def test_step_response_equals_forced_response():
    spec = LinearPlantSpec(tf=APPROACH)
    dt = 0.003
    plant = compile_linear({"a": spec}, dt)
    t = np.arange(2001) * dt
    y = _run(plant, np.ones_like(t))[0]
    ref = ct.forced_response(ct.tf(APPROACH["num"], APPROACH["den"]), t, np.ones_like(t)).outputs
    np.testing.assert_allclose(y, ref, rtol=1e-9, atol=1e-12)


def test_piecewise_constant_input_equals_fine_grid_forced_response():
    # A held input changes only at multiples of dt; forced_response on a 200x finer grid (linear interpolation
    # of the input inside the one fine interval that contains each jump) converges to the exact ZOH answer.
    rng = np.random.default_rng(0)
    dt, sub = 0.01, 200
    u_held = rng.uniform(-1, 1, 300)
    sysc = ct.tf([1, 2], [1, 0.8, 4, 1])
    plant = compile_linear({"s": LinearPlantSpec(tf={"num": [1, 2], "den": [1, 0.8, 4, 1]})}, dt)
    y = _run(plant, u_held)[0]
    tf_ = np.arange(len(u_held) * sub + 1) * (dt / sub)
    u_fine = np.append(np.repeat(u_held, sub), u_held[-1])
    # ZOH matches to ~5e-6 here; 'foh' or 'tustin' discretizations miss by ~5e-4, so the tolerance separates them.
    ref = ct.forced_response(sysc, tf_, u_fine).outputs[::sub][: len(u_held)]
    np.testing.assert_allclose(y, ref, atol=2e-4 * np.abs(ref).max())


def test_ss_and_tf_forms_agree_and_padding_is_inert():
    sys2 = ct.ss(ct.tf([2.0], [1.0, 3.0, 2.0]))
    spec_ss = LinearPlantSpec.model_validate({
        "type": "linear", "ss": {"A": sys2.A.tolist(), "B": sys2.B.tolist(), "C": sys2.C.tolist(), "D": [[0]]}})
    conds = {"big": LinearPlantSpec(tf=APPROACH), "small_tf": LinearPlantSpec(tf={"num": [2.0], "den": [1, 3, 2]}),
             "small_ss": spec_ss}
    plant = compile_linear(conds, 0.01)
    assert plant.n_states == 5
    assert plant.order.tolist() == [5, 2, 2]
    u = np.sin(np.arange(500) * 0.05)
    y = _run(plant, u)
    np.testing.assert_allclose(y[1], y[2], rtol=1e-9, atol=1e-12)
    alone = compile_linear({"s": conds["small_tf"]}, 0.01)
    np.testing.assert_allclose(y[1], _run(alone, u)[0], rtol=1e-12, atol=1e-14)
    assert plant.dc_gain == pytest.approx([102.2 / 32.01, 1.0, 1.0])
    assert plant.select(["small_ss", "big"]).names == ("small_ss", "big")


def test_batched_step_shapes_and_purity():
    plant = compile_linear({"a": LinearPlantSpec(tf=APPROACH), "b": LinearPlantSpec(tf={"num": [1], "den": [1, 1]})},
                           0.003)
    rng = np.random.default_rng(1)
    x = rng.normal(size=(7, 2, 5))
    u = rng.normal(size=(7, 2))
    x0 = x.copy()
    xn, y = plant.step(x, u)
    assert xn.shape == (7, 2, 5) and y.shape == (7, 2)
    np.testing.assert_array_equal(x, x0)
    # Individual (3, 1) equals the unbatched matrix product.
    np.testing.assert_allclose(xn[3, 1], plant.Ad[1] @ x[3, 1] + plant.Bd[1] * u[3, 1])
    assert not plant.Ad.flags.writeable


def test_f4_plants_open_loop_poles():
    spec = load_f4(default_spec_path())
    deg = continuous_poles(spec.conditions["degraded"])
    # The degraded plant's phugoid is unstable: +0.0022 +/- 0.152j.
    assert deg[0].real == pytest.approx(0.0022, abs=1e-4)
    assert abs(deg[0].imag) == pytest.approx(0.152, abs=1e-3)
    app = continuous_poles(spec.conditions["approach"])
    assert np.all(app.real < 0)
    for name in ("approach", "degraded", "subsonic", "supersonic"):
        p = continuous_poles(spec.conditions[name])
        assert np.min(np.abs(p + 10.0)) < 2e-3, name  # every plant includes the actuator 10/(s + 10)


def test_actuator_rate_limit_then_saturation():
    spec = LinearPlantSpec(tf={"num": [1], "den": [1, 1]}, saturation=(-1, 2), rate_limit=100.0)
    plant = compile_linear({"a": spec}, 0.01)
    u_prev = np.array([[0.0], [1.9], [0.0]])
    u_cmd = np.array([[5.0], [5.0], [-0.5]])
    u = plant.actuate(u_cmd, u_prev)
    np.testing.assert_allclose(u[:, 0], [1.0, 2.0, -0.5])
    assert plant.limited
    free = compile_linear({"a": LinearPlantSpec(tf={"num": [1], "den": [1, 1]})}, 0.01)
    assert not free.limited
    np.testing.assert_array_equal(free.actuate(u_cmd, u_prev), u_cmd)


@pytest.mark.parametrize("data, msg", [
    ({"tf": {"num": [1, 2, 3], "den": [1, 1]}}, "improper"),
    ({}, "exactly one"),
    ({"tf": {"num": [1], "den": [1, 1]}, "ss": {"A": [[1]], "B": [[1]], "C": [[1]]}}, "exactly one"),
    ({"ss": {"A": [[1, 0]], "B": [[1]], "C": [[1]]}}, "square"),
    ({"ss": {"A": [[1]], "B": [[1], [2]], "C": [[1]]}}, "B must be"),
    ({"tf": {"num": [1], "den": [1, 1]}, "saturation": [1, -1]}, "lo < hi"),
    ({"tf": {"num": [1], "den": [1, 1]}, "rate_limit": -1}, "greater than 0"),
    ({"tf": {"num": [1], "den": [1, 1]}, "gain": 3}, "Extra inputs"),
])
def test_spec_errors(data, msg):
    with pytest.raises(ValidationError, match=msg):
        LinearPlantSpec.model_validate(data)


def test_compile_errors():
    with pytest.raises(SpecError):
        compile_linear({}, 0.01)
    with pytest.raises(SpecError):
        compile_linear({"a": LinearPlantSpec(tf={"num": [1], "den": [1, 1]})}, 0.0)
    with pytest.raises(SpecError, match="static gain"):
        compile_linear({"a": LinearPlantSpec(tf={"num": [2], "den": [1]})}, 0.01)
