"""Batched PID: discretization, gain broadcasting, anti-windup, gain scheduling."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from gfstool.cases.f4 import F4Case, simulate
from gfstool.controllers.base import PidController, ScheduledPidController
from gfstool.controllers.pid import PidConfig, pid_init, pid_step, pid_track, scheduled_pid_step
from gfstool.errors import SimulationError
from gfstool.plants.linear import LinearPlantSpec, compile_linear


def test_hand_computed_sequence():
    cfg = PidConfig(dt=0.1)
    e_seq = [1.0, 0.8, 0.5]
    st_ = pid_init(np.array([[e_seq[0]]]))
    us = []
    for e in e_seq:
        u, st_ = pid_step(st_, np.array([[e]]), 2.0, 0.5, 0.3, cfg)
        us.append(float(u[0, 0]))
    # k=0: ei=0.1, ed=0        -> 2*1   + 0.5*0.1  + 0          = 2.05
    # k=1: ei=0.18, ed=-2      -> 2*0.8 + 0.5*0.18 + 0.3*(-2)  = 1.09
    # k=2: ei=0.23, ed=-3      -> 2*0.5 + 0.5*0.23 + 0.3*(-3)  = 0.215
    assert us == pytest.approx([2.05, 1.09, 0.215])
    assert float(st_.e_int[0, 0]) == pytest.approx(0.23)


def test_derivative_filter():
    dt = 0.01
    ramp = 0.5 * np.arange(400) * dt  # slope 0.5
    raw, filt = pid_init(ramp[None, :1]), pid_init(ramp[None, :1])
    cfg_raw, cfg_f = PidConfig(dt), PidConfig(dt, n_filter=20.0)
    for k, e in enumerate(ramp):
        e2 = np.array([[e]])
        _, raw = pid_step(raw, e2, 0.0, 0.0, 1.0, cfg_raw)
        _, filt = pid_step(filt, e2, 0.0, 0.0, 1.0, cfg_f)
        if k == 5:
            # After 5 steps the N = 20 rad/s filter has reached only 1 - (1/(1 + N dt))^5 of the slope.
            assert float(filt.e_der[0, 0]) == pytest.approx(0.5 * (1 - (1 / 1.2) ** 5), rel=1e-9)
    assert float(raw.e_der[0, 0]) == pytest.approx(0.5, rel=1e-9)
    assert float(filt.e_der[0, 0]) == pytest.approx(0.5, rel=1e-6)


def test_gain_broadcasting_p_and_ps():
    cfg = PidConfig(0.01)
    e = np.array([[1.0, 2.0], [3.0, 4.0]])
    st0 = pid_init(e)
    u1, _ = pid_step(st0, e, np.array([1.0, 2.0]), 0.0, 0.0, cfg)
    np.testing.assert_allclose(u1, [[1, 2], [6, 8]])
    u2, _ = pid_step(st0, e, np.array([[1.0, 0.0], [0.0, 1.0]]), 0.0, 0.0, cfg)
    np.testing.assert_allclose(u2, [[1, 0], [0, 4]])
    with pytest.raises(SimulationError):
        pid_step(st0, e, np.ones(3), 0.0, 0.0, cfg)


@settings(max_examples=50, deadline=None)
@given(st.floats(-5, 5), st.floats(-5, 5), st.floats(0, 10), st.floats(0, 5), st.floats(0, 5))
def test_pid_step_is_pure_and_respects_limits(e0, e1, kp, ki, kd):
    cfg = PidConfig(0.01, u_lo=-1.0, u_hi=1.0)
    st0 = pid_init(np.array([[e0]]))
    before = [a.copy() for a in st0]
    e = np.array([[e1]])
    u, st1 = pid_step(st0, e, kp, ki, kd, cfg)
    for a, b in zip(st0, before):
        np.testing.assert_array_equal(a, b)
    assert -1.0 <= float(u[0, 0]) <= 1.0
    # Clamping never integrates further into a saturated direction.
    if abs(float(st1.u_unsat[0, 0])) > 1 and ki * e1 * np.sign(st1.u_unsat[0, 0]) > 0:
        assert float(st1.e_int[0, 0]) == float(st0.e_int[0, 0])


def _integrator_case(sat):
    # 1/(s + 0.01): nearly an integrator, with a tight actuator limit, 1 unit step, 40 s.
    spec = LinearPlantSpec(tf={"num": [1.0], "den": [1.0, 0.01]}, saturation=sat)
    plant = compile_linear({"p": spec}, 0.01)
    t = np.arange(4001) * 0.01
    return F4Case(plant, t, 1.0, 1e3)


@pytest.mark.parametrize("mode, max_overshoot", [("clamp", 2.0), ("backcalc", 10.0)])
def test_anti_windup_reduces_overshoot(mode, max_overshoot):
    case = _integrator_case((-0.2, 0.2))
    kp, ki, kd = 2.0, 1.0, 0.0
    def run(aw):
        cfg = PidConfig(0.01, anti_windup=aw, u_lo=-0.2, u_hi=0.2)
        return simulate(case, PidController(kp, ki, kd, cfg), 1)
    wound, guarded = run("none"), run(mode)
    m_w, m_g = wound.metrics(final_value=1.0), guarded.metrics(final_value=1.0)
    assert np.all(np.abs(wound.u) <= 0.2 + 1e-12) and np.all(np.abs(guarded.u) <= 0.2 + 1e-12)
    # Measured: none 65.3 % overshoot, Ts 14.0 s; clamp 1.07 %, 5.3 s; backcalc (Tt = Ti = 2 s) 6.3 %, 8.5 s.
    assert float(m_w.overshoot[0, 0]) > 60.0
    assert float(m_g.overshoot[0, 0]) < max_overshoot
    assert float(m_g.Ts[0, 0]) < 0.65 * float(m_w.Ts[0, 0])
    assert 0.05 < float(guarded.sat_frac[0, 0]) < float(wound.sat_frac[0, 0])


def test_no_limits_modes_agree():
    case = _integrator_case(None)
    outs = [simulate(case, PidController(2.0, 1.0, 0.1, PidConfig(0.01, anti_windup=aw)), 1).y
            for aw in ("none", "clamp", "backcalc")]
    np.testing.assert_array_equal(outs[0], outs[1])
    np.testing.assert_array_equal(outs[0], outs[2])


def test_backcalc_uses_tracked_input():
    cfg = PidConfig(0.1, anti_windup="backcalc", tracking_time=1.0, u_lo=-1, u_hi=1)
    e = np.array([[2.0]])
    st0 = pid_init(e)
    u, st1 = pid_step(st0, e, 1.0, 1.0, 0.0, cfg)  # unsat 2 + 0.2 = 2.2 -> 1
    assert float(u[0, 0]) == 1.0
    assert float(st1.excess[0, 0]) == pytest.approx(1.0 - 2.2)
    st1b = pid_track(st1, np.array([[0.5]]))  # e.g. a rate limit applied only 0.5
    assert float(st1b.excess[0, 0]) == pytest.approx(0.5 - 2.2)
    _, st2 = pid_step(st1b, e, 1.0, 1.0, 0.0, cfg)
    # e_int = 0.2 + 0.1 * (2 + (-1.7) / (1 * 1))
    assert float(st2.e_int[0, 0]) == pytest.approx(0.2 + 0.1 * (2 - 1.7))


def test_constant_schedule_equals_fixed_pid():
    case = _integrator_case(None)
    cfg = PidConfig(0.01)
    fixed = simulate(case, PidController(np.array([1.0, 3.0]), 0.5, 0.2, cfg), 2)

    def gains_fn(e, ei, ed):
        kp = np.broadcast_to(np.array([[1.0], [3.0]]), e.shape)
        return kp, np.full(e.shape, 0.5), np.full(e.shape, 0.2)

    sched = simulate(case, ScheduledPidController(gains_fn, cfg), 2)
    np.testing.assert_allclose(sched.y, fixed.y, rtol=1e-12, atol=1e-14)
    st0 = pid_init(np.ones((2, 1)))
    _, _, gains = scheduled_pid_step(st0, np.ones((2, 1)), gains_fn, cfg)
    np.testing.assert_allclose(gains[0], [[1.0], [3.0]])


@pytest.mark.parametrize("kw", [{"dt": 0.0}, {"dt": 0.1, "n_filter": -1.0}, {"dt": 0.1, "anti_windup": "x"},
                                {"dt": 0.1, "u_lo": 1.0, "u_hi": 0.0}, {"dt": 0.1, "tracking_time": 0.0}])
def test_config_errors(kw):
    with pytest.raises(SimulationError):
        PidConfig(**kw)
