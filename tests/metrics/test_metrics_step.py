"""Batched step metrics against control.step_info, and the failure policy."""

from __future__ import annotations

import math

import control as ct
import numpy as np
import pytest

from gfstool.errors import SimulationError
from gfstool.metrics.cost import MODIFIED, ORIGINAL, CostSpec, WeightedCost, trace_cost, weighted_cost
from gfstool.metrics.step import step_metrics

T = np.linspace(0.0, 30.0, 3001)


def _random_stable(rng: np.random.Generator) -> ct.TransferFunction:
    """A random stable SISO system of order 1-4 with a positive or negative DC gain."""
    n = int(rng.integers(1, 5))
    poles = []
    while len(poles) < n:
        if n - len(poles) >= 2 and rng.random() < 0.6:
            re, im = -rng.uniform(0.2, 3.0), rng.uniform(0.2, 4.0)
            poles += [complex(re, im), complex(re, -im)]
        else:
            poles.append(-rng.uniform(0.2, 4.0))
    den = np.real(np.poly(poles))
    nz = int(rng.integers(0, n))
    num = np.real(np.poly(-rng.uniform(0.1, 5.0, nz))) if nz else np.array([1.0])
    num = num * rng.choice([-1.0, 1.0]) * rng.uniform(0.2, 3.0)
    return ct.tf(num, den)


def _traces(seed: int, k: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return np.stack([ct.step_response(_random_stable(rng), T).outputs for _ in range(k)])


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_matches_step_info_on_random_stable_systems(seed):
    ys = _traces(seed, 40)
    m = step_metrics(ys.reshape(4, 10, -1), T, ref=1.0)  # batch shape (4, 10) on purpose
    flat = {k: v.reshape(-1) for k, v in m.as_dict().items()}
    for i, y in enumerate(ys):
        ref = ct.step_info(y, T)
        assert flat["Tr"][i] == pytest.approx(ref["RiseTime"], abs=1e-12)
        assert flat["Ts"][i] == pytest.approx(ref["SettlingTime"], abs=1e-12)
        assert flat["Tp"][i] == pytest.approx(ref["PeakTime"], abs=1e-12)
        assert flat["Mp"][i] == pytest.approx(ref["Peak"], rel=1e-12)
        assert flat["FV"][i] == pytest.approx(ref["SteadyStateValue"], rel=1e-12)
        assert flat["overshoot"][i] == pytest.approx(ref["Overshoot"], rel=1e-9, abs=1e-12)
        assert flat["undershoot"][i] == pytest.approx(ref["Undershoot"], rel=1e-9, abs=1e-12)
        assert not flat["diverged"][i]


def test_matches_step_info_with_given_final_value():
    ys = _traces(7, 20)
    fvs = ys[:, -1] * 1.001  # close to, but not exactly, the last sample
    m = step_metrics(ys, T, final_value=fvs)
    for i, y in enumerate(ys):
        ref = ct.step_info(y, T, final_output=fvs[i])
        assert m.Tr[i] == pytest.approx(ref["RiseTime"], abs=1e-12)
        assert m.Ts[i] == pytest.approx(ref["SettlingTime"], abs=1e-12)
        assert m.overshoot[i] == pytest.approx(ref["Overshoot"], rel=1e-9, abs=1e-12)


def test_custom_thresholds_match_step_info():
    ys = _traces(3, 10)
    m = step_metrics(ys, T, settling_threshold=0.05, rise_limits=(0.05, 0.95))
    for i, y in enumerate(ys):
        ref = ct.step_info(y, T, SettlingTimeThreshold=0.05, RiseTimeLimits=(0.05, 0.95))
        assert m.Tr[i] == pytest.approx(ref["RiseTime"], abs=1e-12)
        assert m.Ts[i] == pytest.approx(ref["SettlingTime"], abs=1e-12)


def test_second_order_known_numbers():
    # wn = 1, zeta = 0.5: overshoot exp(-pi zeta / sqrt(1 - zeta^2)) = 16.303 %, Tp = pi / wd = 3.6276 s.
    t = np.linspace(0, 40, 80001)
    y = ct.step_response(ct.tf([1], [1, 1, 1]), t).outputs
    m = step_metrics(y, t)
    assert float(m.overshoot) == pytest.approx(16.303, abs=2e-3)
    assert float(m.Tp) == pytest.approx(math.pi / math.sqrt(0.75), abs=5e-4)
    assert float(m.Mp) == pytest.approx(1.16303, abs=2e-5)


def test_integral_criteria_and_effort():
    t = np.linspace(0, 2, 2001)
    y = np.where(t >= 1.0, 1.0, 0.0)  # error 1 until t = 1 s; the trapezoid halves the jump interval
    u = np.full_like(t, -2.0)
    m = step_metrics(y, t, ref=1.0, u=u)
    assert float(m.iae) == pytest.approx(0.9995, abs=1e-12)
    assert float(m.ise) == pytest.approx(0.9995, abs=1e-12)
    assert float(m.itae) == pytest.approx(0.999**2 / 2 + 0.0005 * 0.999, abs=1e-12)
    assert float(m.effort) == pytest.approx(4.0)
    assert float(m.energy) == pytest.approx(8.0)
    assert np.isnan(step_metrics(y, t).effort)


def test_diverged_traces_get_inf():
    t = np.linspace(0, 10, 101)
    good = 1 - np.exp(-t)
    nan_tr = good.copy()
    nan_tr[50] = np.nan
    big = np.exp(t)
    ys = np.stack([good, nan_tr, big, good])
    m = step_metrics(ys, t, bound=1e3, diverged=np.array([False, False, False, True]))
    assert m.diverged.tolist() == [False, True, True, True]
    for name in ("Ts", "Tr", "Tp", "Mp", "FV", "overshoot", "iae", "itae"):
        v = getattr(m, name)
        assert np.isfinite(v[0]), name
        assert np.all(np.isinf(v[1:])), name


def test_degenerate_traces():
    t = np.linspace(0, 10, 101)
    zero = np.zeros_like(t)
    slow = 0.5 * (1 - np.exp(-t))  # never reaches 90 % of a requested FV of 1
    m = step_metrics(np.stack([zero, slow]), t, final_value=np.array([0.0, 1.0]))
    assert np.isinf(m.Tr).all()
    assert np.isinf(m.Ts).all()  # slow: last sample outside the 2 % band of 1
    assert not m.diverged.any()


def test_shape_errors():
    with pytest.raises(SimulationError):
        step_metrics(np.zeros((2, 5)), np.zeros(4))


def test_costs():
    t = np.linspace(0, 30, 3001)
    y = ct.step_response(ct.tf([1], [1, 1, 1]), t).outputs
    ys = np.stack([np.stack([y, y]), np.stack([y, np.exp(t)])])  # (P=2, S=2, T)
    m = step_metrics(ys, t, bound=1e3)
    ref = ct.step_info(y, t)
    c_orig = weighted_cost(ORIGINAL, m)
    c_mod = weighted_cost(MODIFIED, m)
    assert c_orig[0] == pytest.approx(ref["SettlingTime"])
    expect = ref["SettlingTime"] + 3 * ref["Overshoot"] / 100 + ref["RiseTime"] + ref["PeakTime"]
    assert c_mod[0] == pytest.approx(expect)
    assert math.isinf(c_mod[1])
    finite = WeightedCost("f", (("Ts", 1.0),), aggregate="max", failure_penalty=1e6)
    assert weighted_cost(finite, m)[1] == 1e6
    assert trace_cost(finite, m).shape == (2, 2)


def test_cost_spec_validation():
    c = CostSpec.model_validate({"terms": {"Ts": 1, "overshoot_frac": 3}}).compile("x")
    assert c.terms == (("Ts", 1.0), ("overshoot_frac", 3.0))
    with pytest.raises(ValueError, match="unknown metric"):
        CostSpec.model_validate({"terms": {"Tz": 1}})
    with pytest.raises(SimulationError):
        WeightedCost("bad", (("Tz", 1.0),))


from hypothesis import given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402


# Powers of two scale exactly, so ties in |y| (flat, settled tails) cannot be broken differently by rounding.
@settings(max_examples=25, deadline=None)
@given(st.integers(0, 10_000), st.sampled_from([0.125, 0.5, 2.0, 8.0]), st.sampled_from([-1.0, 1.0]))
def test_time_metrics_invariant_under_amplitude_scaling(seed, c, sign):
    y = _traces(seed, 1)[0]
    m1 = step_metrics(y, T)
    m2 = step_metrics(sign * c * y, T)
    for name in ("Ts", "Tr", "Tp", "overshoot"):
        assert float(getattr(m2, name)) == pytest.approx(float(getattr(m1, name)), rel=1e-9, abs=1e-9), name
    assert float(m2.Mp) == pytest.approx(c * float(m1.Mp), rel=1e-12)
    assert float(m2.FV) == pytest.approx(sign * c * float(m1.FV), rel=1e-12)
