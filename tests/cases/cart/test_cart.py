"""The two-cart case: hand-tuned FIS numbers, fast == scipy reference, rigid-body limits, breach handling.

Reference numbers (scipy DOP853, rtol 1e-10, numpy FIS, controller evaluated continuously):
J 0.323193, t_f 32.30106 s, x2(500) 99.999909 m, x1_max - L = 0.22 mm, x2_max - L = 0.031 mm.
(Thesis table 2.2: 32.303 s, 99.999821 m, 0.32328; the issue: 0.3232 and 32.301 s.)
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from gfstool.cases.cart import cart_trajectory, evaluate_cart, load_cart_case, rigid_body_limit
from gfstool.fis import compile_fis
from gfstool.sim import kernel as kn
from gfstool.spec.base import validate
from gfstool.spec.fis import FisSpec
from gfstool.spec.yamlload import load_yaml

REPO = Path(__file__).resolve().parents[3]


@pytest.fixture(scope="module")
def fis():
    data, lines = load_yaml(REPO / "specs" / "cart_fis.yaml")
    return compile_fis(validate(FisSpec, data["fis"], lines, ("fis",)))


@pytest.fixture(scope="module")
def case():
    return load_cart_case(REPO / "specs" / "cart_plant.yaml")


def _cost(case, **kw):
    return type(case)(case.spec, case.plant, case.sim, case.cost.model_copy(update=kw))


def _variants(fis, P, seed=3):
    p = fis.params(P)
    rng = np.random.default_rng(seed)
    p.in_params[1:, 0, 2:4] += rng.uniform(-0.3, 0.3, (P - 1, 1))
    p.in_params[1:, 1, 0:2] = p.in_params[1:, 0, 2:4]
    p.in_params[1:, 4, [0, 2]] *= rng.uniform(0.7, 1.5, (P - 1, 1))
    p.in_params[1:, 3, 2] = p.in_params[1:, 4, 0]
    p.in_params[1:, 5, 1] = p.in_params[1:, 4, 2]
    return p


def test_rigid_body_limits():
    t, J = rigid_body_limit(np.array([3.0, 6.0, 12.0, 20.0]))
    np.testing.assert_allclose(J, [0.3219, 0.4553, 0.6438, 0.8312], atol=5e-5)
    assert t[0] == pytest.approx(2 * np.sqrt(300) - np.sqrt(6))
    assert t[0] == pytest.approx(32.19, abs=5e-3)  # the thesis's 32.19 s (17.32 s + 17.32 s - 2.45 s)


def test_hand_tuned_continuous(fis, case):
    m = evaluate_cart(fis, None, case)
    assert m["status"][0] == kn.ST_OK and not m["breach"][0]
    assert m["J"][0] == pytest.approx(0.323193, abs=2e-6)
    assert m["t_f"][0] == pytest.approx(32.30106, abs=2e-5)
    assert m["x2_final"][0] == pytest.approx(99.999909, abs=2e-6)
    # the hand-tuned FIS touches the wall: cart 1 by ~0.2 mm, cart 2 by ~0.03 mm (inside the 1 mm tolerance)
    assert 1.5e-4 < m["x1_max"][0] - 100 < 3e-4
    assert 1.5e-5 < m["x2_max"][0] - 100 < 5e-5
    assert m["limit_J"][0] == pytest.approx(0.32192, abs=1e-5)
    assert m["J_ratio"][0] == pytest.approx(m["J"][0] / m["limit_J"][0])
    assert 30 < m["effort"][0] < 40  # about 34.65 N s
    # with no tolerance the touch is a breach, and a breach is a failure
    strict = evaluate_cart(fis, None, _cost(case, breach_tolerance=0.0))
    assert strict["breach"][0] and strict["J"][0] == np.inf and strict["status"][0] == kn.ST_BREACH


def test_sampling_matters(fis, case):
    """The issue's numbers: ZOH at 100 Hz J(eq 2.4) ~0.216 with both carts past the wall; RK4 at 0.01 s ~0.3197."""
    full = _cost(case, stop_on_breach=False)
    zoh = evaluate_cart(fis, None, full.with_sim(method="zoh", dt=0.01))
    assert zoh["J_eq24"][0] == pytest.approx(0.216, abs=1e-3)
    assert zoh["x1_max"][0] > 100.05 and zoh["x2_max"][0] > 100.05 and zoh["breach"][0]
    assert zoh["J"][0] == np.inf  # eq 2.4 as printed rewards ending past the wall; J does not
    rk4 = evaluate_cart(fis, None, full.with_sim(method="rk4", dt=0.01))
    assert rk4["J_eq24"][0] == pytest.approx(0.3197, abs=1e-4)
    # the adaptive 5(4) pair agrees with DOP853
    rk45 = evaluate_cart(fis, None, case.with_sim(method="rk45"))
    assert rk45["J"][0] == pytest.approx(0.323193, abs=1e-5)


def test_breach_is_failure(fis, case):
    p = fis.params(2)
    p.in_params[1, 0, 2:4] = [70.0, 70.3]  # individual 1 brakes far too late
    p.in_params[1, 1, 0:2] = [70.0, 70.3]
    m = evaluate_cart(fis, p, case)
    assert not m["breach"][0] and m["breach"][1]
    assert m["J"][1] == np.inf and m["status"][1] == kn.ST_BREACH and np.isnan(m["t_f"][1])
    full = evaluate_cart(fis, p, _cost(case, stop_on_breach=False))
    assert full["J"][1] == np.inf and np.isfinite(full["J_eq24"][1])
    assert full["J"][0] == pytest.approx(m["J"][0], abs=1e-12)


def test_zero_force_rests_at_start(fis, case):
    p = fis.params(1)
    p.cons[:] = 1  # every rule says Zero: the carts never move
    m = evaluate_cart(fis, p, case)
    assert m["status"][0] == kn.ST_REST and m["nfev"][0] <= 2
    assert m["t_f"][0] == 500.0 and m["x2_final"][0] == 0.0 and m["effort"][0] == 0.0
    assert m["J"][0] == pytest.approx(5.0 + 200.0)


def test_mass_override_reaches_limit(fis, case):
    heavy = case.with_params(m1=4.0)
    assert heavy.total_mass == 6.0
    m = evaluate_cart(fis, None, heavy)
    assert m["limit_J"][0] == pytest.approx(0.4553, abs=5e-5)
    assert m["J"][0] > 0.4553 or m["J"][0] == np.inf


def test_fast_equals_reference_short_horizon(fis, case):
    """34 s covers the braking, the band crossing and the wall touches; three individuals. Both take the
    same steps up to rounding, which drifts apart over hundreds of steps; what remains is the integration
    error at rtol 1e-10 (at 1e-9 t_f differs by ~1e-5 s: cart 2 crosses 99 m at under 1 m/s)."""
    short = case.with_params(horizon=34.0)
    p = _variants(fis, 3)
    fast = evaluate_cart(fis, p, short)
    ref = evaluate_cart(fis, p, short, backend="reference")
    for k, tol in (("t_f", 2e-6), ("x2_final", 2e-7), ("x1_max", 2e-7), ("x2_max", 2e-7)):
        np.testing.assert_allclose(fast[k], ref[k], rtol=0, atol=tol, err_msg=k)
    # effort: stage weights vs Gauss-Legendre on the dense output; |F| has kinks, so ~1e-6 relative
    np.testing.assert_allclose(fast["effort"], ref["effort"], rtol=1e-5)
    assert (fast["breach"] == ref["breach"]).all()


@pytest.mark.slow
def test_fast_equals_reference_full_horizon(fis, case):
    fast = evaluate_cart(fis, None, case)
    ref = evaluate_cart(fis, None, case, backend="reference")
    assert ref["J"][0] == pytest.approx(0.323193, abs=2e-6)
    assert ref["t_f"][0] == pytest.approx(32.30106, abs=2e-5)
    for k, tol in (("J", 1e-6), ("t_f", 1e-5), ("x2_final", 1e-6), ("x1_max", 1e-7), ("x2_max", 1e-7)):
        assert fast[k][0] == pytest.approx(ref[k][0], abs=tol), k
    assert fast["effort"][0] == pytest.approx(ref["effort"][0], rel=1e-5)


def test_trajectory(fis, case):
    tr = cart_trajectory(fis, None, case)
    assert list(tr) == ["t", "x1", "x2", "v1", "v2", "F"]
    t = tr["t"]
    assert t[0] == 0.0 and t[-1] == pytest.approx(500.0) and np.all(np.diff(t) > 0)
    assert np.all(np.abs(tr["F"]) <= 1.0) and tr["F"][0] == pytest.approx(1.0)
    i = np.searchsorted(t, 100.0)
    assert abs(tr["x2"][i] - 100) < 1e-3 and abs(tr["v2"][i]) < 1e-3


def test_linear_tail_matches_full_integration(fis, case):
    """sim.tail = linear (the rest of a quiet run in closed form) changes J by < 1e-8 against integrating the
    whole horizon (measured: 3e-10 on these, 1e-9 over every individual of a tune; docs/cart.md), keeps the
    breach decisions and t_f, and saves at least a third of the rhs evaluations."""
    P = 12
    params = _variants(fis, P)
    full = evaluate_cart(fis, params, case)
    tail = evaluate_cart(fis, params, case.with_sim(tail="linear"))
    np.testing.assert_array_equal(full["breach"], tail["breach"])
    ok = np.isfinite(full["J"])
    assert ok.sum() >= 3
    np.testing.assert_allclose(tail["J"][ok], full["J"][ok], rtol=0, atol=1e-8)
    np.testing.assert_allclose(tail["t_f"][ok], full["t_f"][ok], rtol=0, atol=1e-9)
    np.testing.assert_allclose(tail["x2_max"], full["x2_max"], rtol=0, atol=1e-9)
    np.testing.assert_allclose(tail["effort"][ok], full["effort"][ok], rtol=1e-6)
    assert (tail["status"][ok] == kn.ST_TAIL).all()
    assert tail["nfev"][ok].sum() < 0.67 * full["nfev"][ok].sum()


def test_exact_hold_and_tail_against_tight_full_integration(fis, case):
    """specs/cart.yaml's setting (exact steps while the FIS output is constant + linearised tail, rtol 1e-10)
    against DOP853 over the whole horizon at rtol = atol = 1e-12: |dJ| < 2e-7 here (over 200 random genomes:
    1.0e-6 at worst on a J = 20 run, median 5.5e-8, where plain DOP853 at 1e-10 has 7.6e-6 and 1.1e-7;
    docs/cart.md), with the same breach decisions and at most a third of the rhs evaluations."""
    params = _variants(fis, 12)
    ref = evaluate_cart(fis, params, case.with_sim(rtol=1e-12, atol=1e-12))
    fast = evaluate_cart(fis, params, case.with_sim(exact_hold=True, tail="linear"))
    plain = evaluate_cart(fis, params, case)
    np.testing.assert_array_equal(fast["breach"], ref["breach"])
    ok = np.isfinite(ref["J"])
    assert ok.sum() >= 3
    np.testing.assert_allclose(fast["J"][ok], ref["J"][ok], rtol=0, atol=2e-7)
    # t_f to 5e-7 s (5e-9 in J); plain DOP853 at 1e-10 is no closer (printed by -s)
    print("t_f error: fast", np.abs(fast["t_f"][ok] - ref["t_f"][ok]).max(), "plain",
          np.abs(plain["t_f"][ok] - ref["t_f"][ok]).max(), "J error: fast", np.abs(fast["J"][ok] - ref["J"][ok]).max(),
          "plain", np.abs(plain["J"][ok] - ref["J"][ok]).max())
    np.testing.assert_allclose(fast["t_f"][ok], ref["t_f"][ok], rtol=0, atol=5e-7)
    # effort (integral of |F|) is a quadrature no step control watches: DOP853 at 1e-10, 1e-12 and 1e-13
    # disagree on it by up to 1e-4 relative on these runs, whatever the method
    np.testing.assert_allclose(fast["effort"][ok], ref["effort"][ok], rtol=1e-4)
    assert fast["nfev"][ok].sum() < plain["nfev"][ok].sum() / 3


def test_exact_hold_needs_an_affine_plant(fis, case):
    from gfstool.errors import SpecError
    from gfstool.plants.ode import compile_plant

    spec = case.plant.spec.model_copy(update={"derivatives": {**case.plant.spec.derivatives,
                                                              "v1": "K / m1 * (x2 - x1) ** 3"}})
    bad = type(case)(case.spec, compile_plant(spec), case.sim.model_copy(update={"exact_hold": True}), case.cost)
    with pytest.raises(SpecError, match="affine"):
        evaluate_cart(fis, None, bad)
