"""RotorPy bridge: the landing mission flown with RotorPy's quadrotor (optional extra ``gfstool[landing]``).

These tests need the ``rotorpy`` package and fail (they do not skip) without it, naming the package."""

from __future__ import annotations

import sys

import numpy as np
import pytest

from gfstool.errors import MissingExtraError, SimulationError
from gfstool.cases.landing import rotorpy_bridge as rb
from gfstool.cases.landing import vehicle as veh


def _require_rotorpy():
    try:
        import rotorpy  # noqa: F401
    except ImportError:
        pytest.fail("the RotorPy tests need the 'rotorpy' package: pip install 'gfstool[landing]'")


def test_missing_rotorpy_names_the_extra(monkeypatch):
    for name in [m for m in sys.modules if m == "rotorpy" or m.startswith("rotorpy.")]:
        monkeypatch.delitem(sys.modules, name)
    monkeypatch.setitem(sys.modules, "rotorpy", None)  # import rotorpy -> ImportError
    with pytest.raises(MissingExtraError, match=r"rotorpy is not installed.*pip install 'gfstool\[landing\]'"):
        rb.RotorPyVehicle()
    with pytest.raises(MissingExtraError, match=r"pip install 'gfstool\[landing\]'"):
        rb.fly(None, "pid", [("static", 0)])


def test_rotorpy_vehicle_follows_velocity_commands():
    _require_rotorpy()
    vp = veh.VehicleParams()
    m = rb.RotorPyVehicle(k_v=1.0 / vp.tau_xy)
    x = m.initial_state(np.array([[0.0, 0.0, 2.0], [1.0, 1.0, 3.0]]), np.zeros(2))
    v_cmd = np.array([[1.0, 0.0, 0.0], [0.0, -0.5, 0.5]])
    pitch_seen = []
    for _ in range(150):  # 2.5 s
        x = m.step(vp, x, v_cmd, np.zeros(2), np.zeros((2, 3)), 1 / 60)
        pitch_seen.append(x.pitch[0])
    # a P velocity loop (no integrator) against RotorPy's rotor and frame drag: ~15 % steady-state error at 2.9 1/s
    np.testing.assert_allclose(x.v, v_cmd, atol=0.16)
    assert np.all(np.abs(x.v - v_cmd) < np.abs(v_cmd) * 0.3 + 0.01)
    # frames: accelerating towards +x tilts the nose down, which is positive pitch in gfstool's Z-Y-X convention
    assert max(pitch_seen) > 0.05
    assert np.all(np.abs(x.roll) < 0.05) and np.all(np.abs(x.psi) < 1e-3)
    # the setpoint goes through gfstool's flight-controller limits (3 m/s horizontal)
    for _ in range(300):
        x = m.step(vp, x, np.array([[10.0, 0.0, 0.0], [0.0, 0.0, 0.0]]), np.zeros(2), np.zeros((2, 3)), 1 / 60)
    assert 0.75 * vp.v_max_xy < x.v[0, 0] < vp.v_max_xy + 0.05
    # inactive runs are frozen
    p_before = x.p.copy()
    x = m.step(vp, x, v_cmd, np.zeros(2), np.zeros((2, 3)), 1 / 60, active=np.array([False, True]))
    np.testing.assert_array_equal(x.p[0], p_before[0])
    assert not np.array_equal(x.p[1], p_before[1])


def test_swap_is_undone_and_bad_options_raise():
    _require_rotorpy()
    from gfstool.cases.landing import lockstep

    real = lockstep.veh
    m = rb.RotorPyVehicle()
    with rb.flown_with(m):
        swapped = lockstep.veh
        assert swapped is not real and swapped.step == m.step and swapped.wind_series is real.wind_series
    assert lockstep.veh is real
    with pytest.raises(SimulationError, match="unknown RotorPy airframe"):
        rb.RotorPyVehicle("nope")
    with pytest.raises(SimulationError, match="k_v must be a positive"):
        rb.RotorPyVehicle(k_v=-1.0)


@pytest.mark.slow
def test_fly_and_compare_landing_mission():
    """PID on the moving pad, flown by gfstool's model and by RotorPy (about 15 s)."""
    _require_rotorpy()
    from gfstool.cases.landing.sim import LandingConfig, simulate

    cfg = LandingConfig()
    scen = [("moving", 0)]
    res = rb.fly(cfg, "pid", scen, record=True)
    ref = simulate(cfg, "pid", scen, record=True)
    assert res.sequence(0, 0)[:3] == ["ARM", "TRACK", "APPROACH"]
    assert set(res.metrics) == set(ref.metrics)
    # not gfstool's model in disguise: the RotorPy flight differs
    n = min(len(res.t_control), len(ref.t_control))
    assert not np.allclose(res.traj["p_vehicle"][:n], ref.traj["p_vehicle"][:n], equal_nan=True)
    c = rb.compare(cfg, controllers=("pid",), scenarios=scen)
    row = c.runs[0]
    assert row["success_gfstool"] == bool(ref.metrics["success"][0, 0])
    if bool(ref.metrics["landed"][0, 0]) and row["offset_rotorpy"] == row["offset_rotorpy"]:
        assert row["offset_diff"] == pytest.approx(row["offset_rotorpy"] - row["offset_gfstool"])
    assert "| pid | moving #0 |" in c.table()
    assert 0.0 <= c.summary["pid"]["success_agreement"] <= 1.0
