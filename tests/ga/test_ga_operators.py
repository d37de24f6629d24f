"""Properties of the genetic operators: bounds, integrality, no input mutation, the thesis's formulas."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from gfstool.ga import operators as op

FLOATS = st.floats(-1e3, 1e3, allow_nan=False, allow_infinity=False)


@st.composite
def boxed_pairs(draw, integer: bool = False):
    """(p1, p2, lower, upper) with N rows, G genes, parents inside the bounds."""
    N = draw(st.integers(1, 6))
    G = draw(st.integers(1, 7))
    if integer:
        lo = draw(arrays(float, G, elements=st.integers(-5, 5).map(float)))
        span = draw(arrays(float, G, elements=st.integers(0, 6).map(float)))
    else:
        lo = draw(arrays(float, G, elements=FLOATS))
        span = draw(arrays(float, G, elements=st.floats(0, 1e3)))
    hi = lo + span
    u1 = draw(arrays(float, (N, G), elements=st.floats(0, 1)))
    u2 = draw(arrays(float, (N, G), elements=st.floats(0, 1)))
    p1 = np.clip(lo + u1 * span, lo, hi)
    p2 = np.clip(lo + u2 * span, lo, hi)
    if integer:
        p1, p2 = np.round(p1), np.round(p2)
    return p1, p2, lo, hi


def _inside(x, lo, hi):
    return bool(np.all(x >= lo) and np.all(x <= hi))


@settings(max_examples=200, deadline=None)
@given(boxed_pairs(), st.one_of(st.none(), st.floats(0, 3)), st.integers(0, 2**32 - 1))
def test_blx_alpha_in_bounds_no_mutation(data, alpha, seed):
    p1, p2, lo, hi = data
    copies = [a.copy() for a in data]
    c = op.blx_alpha(np.random.default_rng(seed), p1, p2, lo, hi, alpha)
    assert c.shape == p1.shape
    assert _inside(c, lo, hi)
    for a, b in zip(data, copies):
        np.testing.assert_array_equal(a, b)
    ilo, ihi = op.blx_interval(p1, p2, lo, hi, alpha)
    assert np.all(c >= ilo) and np.all(c <= ihi)


@settings(max_examples=200, deadline=None)
@given(boxed_pairs())
def test_adaptive_blx_interval_is_the_thesis_formula(data):
    p1, p2, lo, hi = data
    ilo, ihi = op.blx_interval(p1, p2, lo, hi, None)
    xmin, xmax = np.minimum(p1, p2), np.maximum(p1, p2)
    for r in range(p1.shape[0]):
        for g in range(p1.shape[1]):
            a_, b = lo[g], hi[g]
            I = (xmax[r, g] - xmin[r, g]) / (b - a_) if b > a_ else 0.0
            a = min(xmin[r, g] - a_, b - xmax[r, g])
            assert ilo[r, g] == pytest.approx(xmin[r, g] - I * a, abs=1e-9)
            assert ihi[r, g] == pytest.approx(xmax[r, g] + I * a, abs=1e-9)


def test_adaptive_blx_interval_numbers():
    # range [0, 10]: parents 2 and 4 -> I = 0.2, a = min(2, 6) = 2 -> [1.6, 4.4]
    lo, hi = op.blx_interval(np.array([[2.0]]), np.array([[4.0]]), np.array([0.0]), np.array([10.0]))
    assert (lo[0, 0], hi[0, 0]) == pytest.approx((1.6, 4.4))
    # classic alpha 0.5: I = 2 -> [1, 5]; near a bound it is clipped: parents 0.5, 1.5 -> [0, 2]
    lo, hi = op.blx_interval(np.array([[2.0, 0.5]]), np.array([[4.0, 1.5]]), np.zeros(2), np.full(2, 10.0), 0.5)
    np.testing.assert_allclose(lo, [[1.0, 0.0]])
    np.testing.assert_allclose(hi, [[5.0, 2.0]])


def test_blx_alpha_samples_fill_the_interval():
    rng = np.random.default_rng(0)
    p1 = np.full((20000, 1), 2.0)
    p2 = np.full((20000, 1), 4.0)
    c = op.blx_alpha(rng, p1, p2, np.array([0.0]), np.array([10.0]))
    assert c.min() == pytest.approx(1.6, abs=1e-3) and c.max() == pytest.approx(4.4, abs=1e-3)
    assert c.mean() == pytest.approx(3.0, abs=0.02)


@settings(max_examples=200, deadline=None)
@given(boxed_pairs(), st.integers(0, 2**32 - 1))
def test_flat_crossover_complementary(data, seed):
    p1, p2, lo, hi = data
    a, b = p1.copy(), p2.copy()
    c1, c2 = op.flat_crossover(np.random.default_rng(seed), p1, p2)
    np.testing.assert_array_equal(p1, a)
    np.testing.assert_array_equal(p2, b)
    scale = np.maximum(np.abs(p1) + np.abs(p2), 1.0)
    assert np.all(np.abs((c1 + c2) - (p1 + p2)) <= 1e-12 * scale)
    pmin, pmax = np.minimum(p1, p2), np.maximum(p1, p2)
    assert np.all(c1 >= pmin) and np.all(c1 <= pmax) and np.all(c2 >= pmin) and np.all(c2 <= pmax)


def test_flat_crossover_numbers():
    class FixedRng:
        def random(self, shape):
            return np.full(shape, 0.25)

    c1, c2 = op.flat_crossover(FixedRng(), np.array([[0.0, 8.0]]), np.array([[4.0, 0.0]]))
    np.testing.assert_allclose(c1, [[3.0, 6.0]])  # 0.25 p_min + 0.75 p_max
    np.testing.assert_allclose(c2, [[1.0, 2.0]])  # 0.75 p_min + 0.25 p_max


@settings(max_examples=200, deadline=None)
@given(boxed_pairs(integer=True), st.integers(1, 5), st.integers(0, 2**32 - 1))
def test_n_point_crossover_swaps_segments(data, n_points, seed):
    p1, p2, lo, hi = data
    a, b = p1.copy(), p2.copy()
    c1, c2 = op.n_point_crossover(np.random.default_rng(seed), p1, p2, n_points)
    np.testing.assert_array_equal(p1, a)
    np.testing.assert_array_equal(p2, b)
    # every gene comes from one parent and the other child got the other parent's gene
    from_p1 = c1 == p1
    assert np.all(from_p1 | (c1 == p2))
    np.testing.assert_array_equal(c1 + c2, p1 + p2)  # complementary: c2 holds what c1 did not take
    np.testing.assert_array_equal(np.sort(np.stack([c1, c2]), 0), np.sort(np.stack([p1, p2]), 0))
    assert np.all(c1 == np.round(c1)) and _inside(c1, lo, hi) and _inside(c2, lo, hi)


def test_n_point_crossover_number_of_segments():
    rng = np.random.default_rng(3)
    p1 = np.zeros((500, 10))
    p2 = np.ones((500, 10))
    c1, c2 = op.n_point_crossover(rng, p1, p2, 2)
    switches = np.abs(np.diff(c1, axis=1)).sum(axis=1)
    np.testing.assert_array_equal(switches, 2)  # two distinct cuts -> exactly two switches
    assert np.all(c1[:, 0] == 0) and np.all(c2 == 1 - c1)


@settings(max_examples=200, deadline=None)
@given(boxed_pairs(), st.integers(0, 60), st.integers(1, 60), st.floats(0.1, 5), st.integers(0, 8),
       st.integers(0, 2**32 - 1))
def test_non_uniform_mutation_in_bounds(data, t, t_max, b, n_genes, seed):
    x, _, lo, hi = data
    a = x.copy()
    y = op.non_uniform_mutation(np.random.default_rng(seed), x, lo, hi, t, t_max, b, n_genes)
    np.testing.assert_array_equal(x, a)
    assert _inside(y, lo, hi)
    changed = (y != x).sum(axis=1)
    assert np.all(changed <= min(n_genes, x.shape[1]))
    if t >= t_max:
        np.testing.assert_array_equal(y, x)


def test_non_uniform_delta_formula_and_shrinking():
    lam = np.array([0.3])
    y = np.array([2.0])
    assert op.non_uniform_delta(0, 50, y, lam, 1.5)[0] == pytest.approx(2.0 * (1 - 0.3))
    assert op.non_uniform_delta(25, 50, y, lam, 1.5)[0] == pytest.approx(2.0 * (1 - 0.3 ** (0.5**1.5)))
    assert op.non_uniform_delta(50, 50, y, lam, 1.5)[0] == 0.0
    # the expected step shrinks monotonically with t
    rng = np.random.default_rng(0)
    lam = rng.random(20000)
    means = [op.non_uniform_delta(t, 50, np.ones(1), lam, 1.5).mean() for t in (0, 10, 25, 40, 49, 50)]
    assert means[0] == pytest.approx(0.5, abs=0.01)
    assert all(m1 > m2 for m1, m2 in zip(means, means[1:]))
    assert means[-1] == 0.0


def test_non_uniform_mutation_directions():
    rng = np.random.default_rng(1)
    x = np.full((4000, 1), 4.0)
    y = op.non_uniform_mutation(rng, x, np.array([0.0]), np.array([10.0]), 0, 50, 1.5, 1)
    up, down = y[y > 4.0], y[y < 4.0]
    assert 0.45 < up.size / 4000 < 0.55  # fair coin
    assert up.mean() == pytest.approx(7.0, abs=0.15)  # uniform on [4, 10] at t = 0
    assert down.mean() == pytest.approx(2.0, abs=0.1)  # uniform on [0, 4]


@settings(max_examples=200, deadline=None)
@given(boxed_pairs(integer=True), st.integers(0, 8), st.integers(0, 2**32 - 1))
def test_redraw_mutation_integral_and_changes(data, n_genes, seed):
    x, _, lo, hi = data
    a = x.copy()
    y = op.redraw_mutation(np.random.default_rng(seed), x, lo, hi, n_genes)
    np.testing.assert_array_equal(x, a)
    assert _inside(y, lo, hi) and np.all(y == np.round(y))
    m = min(n_genes, x.shape[1])
    n_multi = int((hi > lo).sum())
    changed = (y != x).sum(axis=1)
    assert np.all(changed <= m)
    if n_multi == x.shape[1]:  # every gene has another value to go to
        np.testing.assert_array_equal(changed, m)


def test_redraw_mutation_uniform_over_other_values():
    rng = np.random.default_rng(2)
    x = np.full((9000, 1), 1.0)
    y = op.redraw_mutation(rng, x, np.array([0.0]), np.array([3.0]), 1)
    counts = np.bincount(y[:, 0].astype(int), minlength=4)
    assert counts[1] == 0
    np.testing.assert_allclose(counts[[0, 2, 3]] / 9000, 1 / 3, atol=0.02)


@settings(max_examples=100, deadline=None)
@given(arrays(float, st.integers(3, 30), elements=st.one_of(FLOATS, st.just(np.nan), st.just(np.inf))),
       st.integers(0, 2**32 - 1))
def test_tournament_winners_distinct_and_not_excluded(costs, seed):
    P = costs.size
    exclude = np.arange(min(2, P))
    n = (P - exclude.size) // 3
    c = costs.copy()
    idx = op.tournament_select(np.random.default_rng(seed), costs, n, 3, exclude=exclude)
    np.testing.assert_array_equal(costs, c)
    assert idx.shape == (n,)
    assert len(set(idx.tolist())) == n
    assert not set(idx.tolist()) & set(exclude.tolist())


def test_tournament_winner_is_best_of_draw_and_nan_loses():
    costs = np.array([np.nan, 5.0, 1.0])
    idx = op.tournament_select(np.random.default_rng(0), costs, 1, k=3)
    assert idx.tolist() == [2]  # NaN counts as +inf
    # the worst individual can never win a tournament of 3 distinct ones
    rng = np.random.default_rng(1)
    costs = np.arange(10.0)
    wins = np.concatenate([op.tournament_select(rng, costs, 1, 3) for _ in range(2000)])
    assert wins.max() <= 7
    # P(best of 3 from 10 is index 0) = 3/10
    assert np.mean(wins == 0) == pytest.approx(0.3, abs=0.03)


def test_tournament_falls_back_to_whole_population():
    idx = op.tournament_select(np.random.default_rng(0), np.arange(4.0), 4, k=3)
    # after 2 winners only 2 remain (< k): tournaments draw from all 4 again, repeats become possible
    assert len(set(idx[:2].tolist())) == 2 and idx.shape == (4,)


def test_ranked_triangular_distribution():
    rng = np.random.default_rng(0)
    costs = np.array([3.0, 0.0, 2.0, 1.0, np.nan])  # ranks: idx1, idx3, idx2, idx0, idx4
    idx = op.ranked_triangular_select(rng, costs, 150000)
    freq = np.bincount(idx, minlength=5) / idx.size
    expected = np.array([2, 5, 3, 4, 1]) / 15.0
    np.testing.assert_allclose(freq, expected, atol=0.005)
    np.testing.assert_allclose(op.triangular_rank_weights(4), [0.4, 0.3, 0.2, 0.1])
