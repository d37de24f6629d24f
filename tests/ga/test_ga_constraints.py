"""Constraint handling in the GA: Deb's feasibility rules against an independent comparator, the death
penalty equal to the thesis's +inf costs bit for bit, and resume through a checkpoint in both modes."""

from __future__ import annotations

import functools
import math

import numpy as np
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st

from gfstool.ga import GeneSpace, GeneticAlgorithm, load_checkpoint, save_checkpoint
from gfstool.ga import constraints as cons
from gfstool.spec.base import validate
from gfstool.spec.ga import GaSpec


def spec(**kw):
    return validate(GaSpec, kw)


SPACE = GeneSpace(np.full(4, -2.0), np.full(4, 3.0))


def problem(X):
    """Sphere around 2 with the constraint x0 <= 1 (violation x0 - 1): the optimum (1, 2, 2, 2) is on the
    constraint's edge, like the two-cart optimum on the wall. NaN costs where x1 > 2.9 (failed runs)."""
    c = ((X - 2.0) ** 2).sum(axis=1)
    c[X[:, 1] > 2.9] = np.nan
    return c, np.maximum(X[:, 0] - 1.0, 0.0)


def deb_cmp(a, b):
    """Deb 2000 written out as a comparator on (cost, violation) pairs (failed = cost +inf: worst of all)."""
    ca, va, cb, vb = (float(t) for t in (*a, *b))
    fa, fb = math.isinf(ca), math.isinf(cb)
    if fa != fb:
        return 1 if fa else -1
    if fa:
        return 0
    if (va == 0) != (vb == 0):
        return -1 if va == 0 else 1
    if va != vb:
        return -1 if va < vb else 1
    return (ca > cb) - (ca < cb)


vals = st.floats(0, 5, allow_nan=False)


@given(st.lists(st.tuples(st.one_of(vals, st.just(math.inf), st.just(math.nan)),
                          st.one_of(st.just(0.0), vals)), min_size=1, max_size=12))
@example([(1.0, 0.5), (0.0, 0.7), (3.0, 0.0), (math.nan, 0.0)])
@settings(max_examples=200, deadline=None)
def test_feasibility_order_is_debs_rules(rows):
    c, v = cons.clean(np.array([r[0] for r in rows]), np.array([r[1] for r in rows]))
    got = cons.order(c, v, "feasibility")
    want = sorted(range(len(rows)), key=functools.cmp_to_key(lambda i, j: deb_cmp((c[i], v[i]), (c[j], v[j]))
                                                                or (i - j)))
    assert [(c[i], v[i]) for i in got] == [(c[i], v[i]) for i in want]
    fit = cons.fitness(c, v, "feasibility")
    assert sorted(fit.tolist()) == list(range(len(rows)))
    assert [fit[i] for i in got] == list(range(len(rows)))


def _run(s, cost_fn, n=None):
    ga = GeneticAlgorithm(SPACE, s)
    k = 0
    while not ga.done and (n is None or k < n):
        X = ga.ask()
        c, v = cost_fn(X)
        ga.tell(c, v)
        k += 1
    return ga


def _hist(ga):
    return [tuple(h.__dict__[k] for k in h.__dict__ if k != "elapsed_s") for h in ga.history]


def test_death_mode_is_the_thesis_inf_cost_bit_for_bit():
    s = spec(population=12, termination={"generations": 15}, seed=4)
    death = _run(s, problem)

    def as_inf(X):  # what the thesis's cost did: +inf where violated, no violations told
        c, v = problem(X)
        return np.where(v > 0, np.inf, c), None

    old = _run(s, as_inf)
    assert [h[:7] for h in _hist(death)] == [h[:7] for h in _hist(old)]
    np.testing.assert_array_equal(death.best_x, old.best_x)
    assert death.best_cost == old.best_cost and death.best_violation == 0.0
    assert death._rng.bit_generator.state == old._rng.bit_generator.state


def test_feasibility_mode_keeps_the_best_feasible_and_records_feasibility():
    s = spec(population=12, termination={"generations": 30}, seed=2, constraints="feasibility")
    ga = _run(s, problem)
    assert ga.best_violation == 0.0 and ga.best_x[0] <= 1.0
    c, v = problem(ga.best_x[None])
    assert c[0] == ga.best_cost and v[0] == 0.0
    keys = [(h.best_violation, h.best) for h in ga.history]
    assert keys == sorted(keys, reverse=True)  # the best never gets worse under Deb's rules
    for h in ga.history:
        assert 0 <= h.feasible <= s.population and h.min_violation >= 0
    assert any(h.feasible < s.population for h in ga.history)


def test_all_infeasible_generation_picks_the_least_violating():
    s = spec(population=6, termination={"generations": 1}, constraints="feasibility")
    ga = GeneticAlgorithm(SPACE, s)
    X = ga.ask()
    ga.tell(np.arange(6.0), np.array([3.0, 2.0, 0.5, 1.0, 4.0, 5.0]))
    assert ga.best_violation == 0.5 and ga.best_cost == 2.0
    h = ga.history[0]
    assert (h.feasible, h.min_violation) == (0, 0.5) and math.isnan(h.mean)
    np.testing.assert_array_equal(ga.best_x, X[2])


@pytest.mark.parametrize("mode", ["death", "feasibility"])
@pytest.mark.parametrize("stop", [3, 9, 10, 13])  # mid-GA, the GA's last generation, inside the polish
def test_resume_through_a_checkpoint_is_bit_identical(tmp_path, mode, stop):
    s = spec(population=10, termination={"generations": 12}, seed=7, constraints=mode,
             polish={"fraction": 0.3, "step": 0.05})
    full = _run(s, problem)
    part = _run(s, problem, stop)
    save_checkpoint(tmp_path / "ga.json", part.state_dict())
    resumed = GeneticAlgorithm.from_state_dict(load_checkpoint(tmp_path / "ga.json"))
    while not resumed.done:
        c, v = problem(resumed.ask())
        resumed.tell(c, v)
    assert _hist(resumed) == _hist(full)
    np.testing.assert_array_equal(resumed.best_x, full.best_x)
    assert (resumed.best_cost, resumed.best_violation) == (full.best_cost, full.best_violation)
    assert resumed.evaluations == full.evaluations == s.budget()


def test_old_states_without_violations_still_load():
    s = spec(population=8, termination={"generations": 3}, seed=1)
    ga = _run(s, problem, 2)
    state = ga.state_dict()
    for k in ("violations", "best_violation", "polish", "polish_start"):
        state.pop(k)
    state["history"] = [r[:8] for r in state["history"]]
    again = GeneticAlgorithm.from_state_dict(state)
    assert again.best_violation == 0.0 and again.violations.tolist() == [0.0] * 8
    c, v = problem(again.ask())
    again.tell(c, v)


def test_bad_violation_count_is_one_error():
    ga = GeneticAlgorithm(SPACE, spec(population=4))
    with pytest.raises(Exception, match="expected 4 violations"):
        ga.tell(np.zeros(4), np.zeros(3))


def test_thesis_switch_restores_the_thesis_ga_and_polish_budget():
    s = spec(constraints="feasibility", polish={"fraction": 0.2}, thesis=True)
    assert (s.constraints, s.polish) == ("death", None) and s == spec(thesis=True)
    p = spec(polish={"fraction": 0.2})
    assert (p.budget(), p.ga_generations()) == (870, 39)  # 20 + 39 * 17 = 683 GA evaluations, 187 polish
    assert spec().ga_generations() == 50


def test_polish_stays_in_bounds_and_spends_exactly_the_budget():
    space = GeneSpace(np.array([0.0, -1.0, 0.0]), np.array([1.0, 1.0, 5.0]), np.array([False, False, True]))
    s = spec(population=8, termination={"generations": 6}, seed=3, polish={"fraction": 0.5, "step": 0.3})
    ga = GeneticAlgorithm(space, s)
    seen = []
    while not ga.done:
        X = ga.ask()
        assert ((X >= space.lower) & (X <= space.upper)).all() and (X[:, 2] == np.round(X[:, 2])).all()
        seen.append(X)
        ga.tell(((X - np.array([0.9, 0.95, 4.0])) ** 2).sum(axis=1))
    assert ga.evaluations == s.budget() and ga.polish_start == s.ga_generations() + 1
    before = ga.history[ga.polish_start - 1].best
    assert ga.best_cost < before  # the pattern search improved on the GA's best
