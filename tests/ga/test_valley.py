"""The valley polish (``polish: {method: valley}``, gfstool/ga/valley.py): the kink of a V from three points,
the 1-D correction on an exact V, the polish beating the compass search on a narrow V-shaped valley whose
floor ends on a constraint (the two-cart problem's shape, docs/ga.md), bounds and budget, determinism, and a
resume through a checkpoint file bit for bit at every kind of stop (probe, start correction, trials)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st

from gfstool.ga import GeneSpace, load_checkpoint, save_checkpoint
from gfstool.ga import valley
from gfstool.ga.optimizers import make_optimizer, restore_optimizer
from gfstool.spec.base import validate
from gfstool.spec.ga import GaSpec

SPACE = GeneSpace(np.zeros(5), np.ones(5))
START = np.array([[0.45, 0.5, 0.5, 0.3, 0.5]])


def spec(**kw):
    return validate(GaSpec, kw)


def floor(X):
    """A narrow V valley: cost -0.01 x0 + 100 |g| + 0.001 (x3 - 0.5)^2 with g = x0 + 0.3 x1 + 0.2 x2 - 0.8
    (the floor g = 0 cuts the box diagonally), and the constraint g <= 0.001 just past the floor. The optimum
    is x0 = 0.8, x1 = x2 = 0, x3 = 0.5 (cost -0.008); a step along one gene off the floor costs 100 per unit
    of g against a gain of 0.01, so a compass search stalls where it lands on the floor."""
    g = X[:, 0] + 0.3 * X[:, 1] + 0.2 * X[:, 2] - 0.8
    return -0.01 * X[:, 0] + 100 * np.abs(g) + 0.001 * (X[:, 3] - 0.5) ** 2, np.maximum(g - 0.001, 0.0)


def drive(opt, fn=floor, stop=None):
    n = 0
    while not opt.done and (stop is None or n < stop):
        X = opt.ask()
        assert np.all(X >= opt.space.lower) and np.all(X <= opt.space.upper)
        c, v = fn(X)
        opt.tell(c, v)
        n += 1
    return opt


# ------------------------------------------------------------------------------------------ the 1-D pieces
@given(st.floats(-5, 5), st.floats(0.1, 50), st.floats(0.1, 50), st.floats(-1, 1),
       st.floats(0.01, 1), st.floats(0.01, 1), st.floats(0.01, 1))
@example(0.3, 4.4, 4.4, 0.0, 0.2, 0.1, 0.3)
@settings(max_examples=200, deadline=None)
def test_v_kink_is_exact_on_a_symmetric_v(k, sl, sr_unused, c0, da, db, dm):
    """Three points on a V with equal and opposite slopes (one side may hold two of them): the kink is found
    exactly (to rounding) from them alone; with an outer point on the other side, also for unequal slopes."""
    s = sl

    def f(t):
        return c0 + s * abs(t - k)

    for a, m, b in ((k - da - dm, k - dm, k + db), (k - da, k + dm, k + dm + db)):
        if not (f(m) <= f(a) and f(m) <= f(b)):
            continue
        t = valley.v_kink([a, f(a), 0.0], [m, f(m), 0.0], [b, f(b), 0.0])
        if t is not None:
            assert t == pytest.approx(k, abs=1e-9 * (1 + abs(k)) * (1 + s))


def test_v_kink_uses_the_outer_slope_when_the_v_is_lopsided():
    def f(t):
        return -4.0 * t if t < 0.3 else -1.2 + 9.0 * (t - 0.3)  # slopes -4 and +9, kink at 0.3

    a, m, b, out = 0.0, 0.2, 0.5, 0.7
    pts = [[t, f(t), 0.0] for t in (a, m, b, out)]
    assert valley.v_kink(*pts[:3], None, pts[3]) == pytest.approx(0.3, abs=1e-12)
    # an infeasible point carries no slope: no kink from it
    assert valley.v_kink(pts[0], pts[1], [b, f(b), 0.2]) is None


def test_start_correction_lands_on_the_kink_of_a_v():
    """From a point off the floor (g = -0.1), the first correction along the stiff gene x0 reaches the floor
    in at most 2 line_evals evaluations after the probe: to 1e-6 in g, the error of a mirrored slope on this
    V (slopes -100.01 and +99.99: 1e-4 of the last bracket, about 1e-3 wide here)."""
    sp = spec(population=4, composition={"elites": 1, "crossover": 2, "mutated": 1, "immigrants": 0},
              termination={"generations": 0}, constraints="feasibility", polish={"method": "valley", "fraction": 0.9})
    x = START[0]
    state = valley.start(x, *map(float, (floor(START)[0][0], 0.0)), sp.polish, SPACE)
    X = valley.candidates(state, SPACE)
    assert X.shape == (10, 5)
    c, v = floor(X)
    state = valley.update(state, X, c, v, SPACE)
    assert state["stiff"] == 0  # x0 moves g the most
    n = 0
    while state["trial"] is False and not state["done"]:
        X = valley.candidates(state, SPACE)
        assert X.shape == (1, 5)
        c, v = floor(X)
        state = valley.update(state, X, c, v, SPACE)
        n += 1
    x = np.asarray(state["x"])
    g = x[0] + 0.3 * x[1] + 0.2 * x[2] - 0.8
    assert abs(g) < 1e-6 and n <= 2 * sp.polish.line_evals


# ------------------------------------------------------------------------------------------ the polish
@pytest.mark.parametrize("name", ["ga", "shade", "cmaes", "pso"])
def test_valley_polish_beats_the_pattern_search_on_a_narrow_valley(name):
    """Same optimizer, seed, start and budget: the valley polish ends lower than the compass search, which
    stops on the floor where the main phase left it, and at least 30 % of the way from there to the optimum."""
    ends = {}
    for method in ("pattern", "valley"):
        s = spec(optimizer=name, constraints="feasibility", seed=3, polish={"method": method, "fraction": 0.5})
        opt = drive(make_optimizer(SPACE, s, initial=START))
        assert opt.evaluations <= s.budget() and opt.best_violation == 0.0
        ends[method] = opt
    pat, val = ends["pattern"], ends["valley"]
    start = val.history[val.polish_start - 1].best
    assert val.best_cost < pat.best_cost
    assert start - val.best_cost >= 0.3 * (start - (-0.008))
    assert val.evaluations == val.spec.budget()  # its steps never all fall below min_step here


def test_every_point_is_in_the_box_and_the_budget_is_exact_with_genes_at_the_bounds():
    """The optimum's genes x1 = x2 = 0 are on the lower bound: trials there are clipped or skipped."""
    s = spec(population=10, termination={"generations": 30}, seed=1, constraints="death",
             polish={"method": "valley", "fraction": 0.6, "step": 0.2})
    opt = drive(make_optimizer(SPACE, s, initial=START))
    assert opt.evaluations == s.budget()
    assert opt.best_cost < floor(START)[0][0]


def test_fixed_genes_and_a_single_free_gene():
    space = GeneSpace(np.array([0.0, 0.3, 0.0]), np.array([1.0, 0.3, 0.0]))

    def f(X):
        return np.abs(X[:, 0] - 0.61), np.zeros(X.shape[0])

    s = spec(population=6, termination={"generations": 3}, seed=2, polish={"method": "valley", "fraction": 0.5})
    opt = drive(make_optimizer(space, s), f)
    assert opt.best_x[0] == pytest.approx(0.61, abs=1e-8)
    assert opt.done and opt.evaluations <= s.budget()  # done when the only free gene is corrected


# ------------------------------------------------------------------------------------------ determinism, resume
@pytest.mark.parametrize("name", ["ga", "cmaes"])
def test_same_seed_same_run(name):
    s = spec(optimizer=name, termination={"generations": 20}, seed=4, constraints="feasibility",
             polish={"method": "valley", "fraction": 0.5})
    a = drive(make_optimizer(SPACE, s, initial=START))
    b = drive(make_optimizer(SPACE, s, initial=START))
    np.testing.assert_array_equal(a.history_array()[:, [0, 1, 2, 3, 4, 5, 7, 8, 9, 10]],
                                  b.history_array()[:, [0, 1, 2, 3, 4, 5, 7, 8, 9, 10]])
    assert a.state_dict()["polish"] == b.state_dict()["polish"]
    np.testing.assert_array_equal(a.best_x, b.best_x)


def _hist(opt):
    """History rows without elapsed_s, as reprs (NaN statistics compare equal)."""
    return [repr(tuple(v for i, v in enumerate(row) if i != 6)) for row in opt.history_array().tolist()]


@pytest.mark.parametrize("name", ["ga", "shade"])
@pytest.mark.parametrize("extra", [0, 1, 2, 9, 40])  # at the probe, in the start correction, in trials
def test_resume_from_a_checkpoint_file_is_bit_identical(name, extra, tmp_path):
    s = spec(optimizer=name, termination={"generations": 10}, seed=6, constraints="feasibility",
             polish={"method": "valley", "fraction": 0.5})
    full = drive(make_optimizer(SPACE, s, initial=START))
    probe = full.polish_start
    part = drive(make_optimizer(SPACE, s, initial=START), stop=probe + extra)
    assert not part.done and part.state_dict()["polish"] is not None
    save_checkpoint(tmp_path / "ck.json", part.state_dict())
    res = drive(restore_optimizer(load_checkpoint(tmp_path / "ck.json")))
    assert _hist(res) == _hist(full)
    assert res.state_dict()["polish"] == full.state_dict()["polish"]
    np.testing.assert_array_equal(res.best_x, full.best_x)
    assert (res.best_cost, res.evaluations) == (full.best_cost, full.evaluations)
