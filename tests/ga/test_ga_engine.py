"""The GA engine: convergence on benchmarks, generation structure, determinism, state and resume."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from gfstool.errors import GfsError, SimulationError, SpecError
from gfstool.ga import GeneSpace, GeneticAlgorithm, from_bounds, load_checkpoint, save_checkpoint
from gfstool.ga.engine import HISTORY_FIELDS
from gfstool.spec.base import validate
from gfstool.spec.ga import GaSpec


def sphere(X):
    return (X**2).sum(axis=1)


def rosenbrock(X):
    return (100.0 * (X[:, 1:] - X[:, :-1] ** 2) ** 2 + (1.0 - X[:, :-1]) ** 2).sum(axis=1)


def rastrigin(X):
    return 10.0 * X.shape[1] + (X**2 - 10.0 * np.cos(2.0 * np.pi * X)).sum(axis=1)


def box(lo, hi, G=5):
    return GeneSpace(np.full(G, float(lo)), np.full(G, float(hi)))


def spec(**kw):
    return validate(GaSpec, kw)


def thesis_space():
    # the two-cart reduced encoding's gene ranges (thesis 2.4.2)
    return from_bounds({"iTrap1": (0.05, 1), "center": (45, 55), "iTriBase1": (0.05, 1), "iTrap2": (0.05, 2),
                        "iTriBase2": (0.05, 2), "oTrap": (0.05, 0.95), "oTriBase": (0.05, 1)})


def mixed_space():
    return from_bounds({"a": (0, 1), "b": (-2, 2), "r0": (0, 2), "r1": (0, 2), "r2": (0, 4), "c": (3, 3)},
                       integer=["r0", "r1", "r2"])


def mixed_cost(X):
    return (X[:, 0] - 0.3) ** 2 + (X[:, 1] - 1.0) ** 2 + (X[:, 2] != 1) + (X[:, 3] != 0) + (X[:, 4] != 3)


# --------------------------------------------------------------------------------------------- benchmarks
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_sphere_5d(seed):
    ga = GeneticAlgorithm(box(-5.12, 5.12), spec(population=40, termination={"generations": 200}, seed=seed))
    ga.run(sphere)
    assert ga.best_cost < 1e-6
    np.testing.assert_allclose(ga.best_x, 0.0, atol=1e-3)
    assert ga.evaluations == 40 + 200 * (40 - 6)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_rastrigin_5d_finds_global_basin(seed):
    ga = GeneticAlgorithm(box(-5.12, 5.12), spec(population=40, termination={"generations": 500}, seed=seed))
    ga.run(rastrigin)
    assert ga.best_cost < 1e-4  # the nearest local minimum has cost ~1
    np.testing.assert_allclose(ga.best_x, 0.0, atol=1e-3)


@pytest.mark.parametrize("seed", [0, 1])
def test_rosenbrock_5d(seed):
    s = spec(population=60, composition={"elites": 6, "crossover": 30, "mutated": 20, "immigrants": 4},
             mutation={"type": "non_uniform", "genes": 5}, termination={"generations": 1000}, seed=seed)
    ga = GeneticAlgorithm(box(-2.048, 2.048), s).run(rosenbrock)
    # 50,000 random samples reach about 5; the valley is slow for a GA (median 0.4 over seeds 0-4)
    assert ga.best_cost < 1.0
    assert ga.best_x[0] == pytest.approx(1.0, abs=0.15)


def test_mixed_integer_space_solved():
    ga = GeneticAlgorithm(mixed_space(), spec(population=20, termination={"generations": 60}, seed=3))
    ga.run(mixed_cost)
    assert ga.best_cost < 1e-3
    assert ga.best_x[2:5].tolist() == [1, 0, 3] and ga.best_x[5] == 3


def test_thesis_configuration_two_cart_like():
    ga = GeneticAlgorithm(thesis_space(), GaSpec())  # 20 individuals, 50 generations
    target = np.array([0.5, 50.0, 0.5, 1.0, 1.0, 0.5, 0.5])
    ga.run(lambda X: (((X - target) / (ga.space.upper - ga.space.lower)) ** 2).sum(axis=1))
    assert len(ga.history) == 51 and ga.evaluations == 20 + 50 * 17
    assert ga.best_cost < 1e-3


# --------------------------------------------------------------------------------------------- structure
def test_generation_structure_and_elites_not_reevaluated():
    space = mixed_space()
    ga = GeneticAlgorithm(space, spec(population=20, termination={"generations": 5}, seed=5))
    X0 = ga.ask()
    assert X0.shape == (20, 6)
    np.testing.assert_array_equal(ga.ask(), X0)  # idempotent
    c0 = mixed_cost(X0)
    ga.tell(c0)
    assert ga.generation == 1
    X1 = ga.ask()
    assert X1.shape == (17, 6)  # only the non-elites
    pop, costs = ga.population, ga.costs
    order = np.argsort(c0, kind="stable")[:3]
    np.testing.assert_array_equal(pop[:3], X0[order])
    np.testing.assert_array_equal(costs[:3], c0[order])
    assert np.all(np.isnan(costs[3:]))
    np.testing.assert_array_equal(pop[3:], X1)
    children, mutants = pop[3:13], pop[13:18]
    for m in mutants:  # a mutated copy differs from some child in <= 2 real and <= 1 integer genes
        diff = children != m
        ok = (diff[:, :2].sum(1) <= 2) & (diff[:, 2:5].sum(1) <= 1) & (diff[:, 5] == 0)
        assert ok.any()
    space.check(pop)


def test_repair_applied_to_every_new_genome():
    space = box(0, 1, G=4)
    seen = []

    def repair(X):
        seen.append(X.shape[0])
        return np.sort(X, axis=1)

    ga = GeneticAlgorithm(space, spec(population=20, termination={"generations": 3}), repair=repair)
    while not ga.done:
        X = ga.ask()
        assert np.all(np.diff(X, axis=1) >= 0)
        ga.tell(sphere(X))
    assert seen[0] == 20 and sum(seen) == 20 + 3 * 17


def test_repair_leaving_bounds_is_an_error():
    with pytest.raises(SpecError, match="repaired genome row 0: gene 'g0'"):
        GeneticAlgorithm(box(0, 1, 2), GaSpec(), repair=lambda X: X + 5)


def test_initial_seeds_in_generation_zero():
    space = thesis_space()
    hand = np.array([[0.5, 50.0, 0.5, 1.0, 1.0, 0.5, 0.5]])
    ga = GeneticAlgorithm(space, GaSpec(), initial=hand)
    np.testing.assert_array_equal(ga.ask()[0], hand[0])
    with pytest.raises(SpecError, match="gene 'center' = 60.0"):
        GeneticAlgorithm(space, GaSpec(), initial=hand + np.array([0, 10, 0, 0, 0, 0, 0]))
    with pytest.raises(SpecError, match="do not fit"):
        GeneticAlgorithm(space, GaSpec(), initial=np.repeat(hand, 21, axis=0))


def test_nan_and_inf_never_best_and_best_never_increases():
    ga = GeneticAlgorithm(box(-1, 1, 3), spec(population=10, termination={"generations": 30}, seed=2))
    rng = np.random.default_rng(0)
    bests = []
    first = True
    while not ga.done:
        X = ga.ask()
        c = sphere(X)
        if first:  # generation 0: everything fails
            c[:] = np.nan
            first = False
        else:
            c[rng.random(c.size) < 0.4] = np.nan
            c[rng.random(c.size) < 0.1] = -np.inf
        ga.tell(c)
        bests.append(ga.best_cost)
        if ga.best_x is not None:
            assert np.isfinite(ga.best_cost) and sphere(ga.best_x[None])[0] == ga.best_cost
    assert ga.history[0].best == np.inf and np.isnan(ga.history[0].mean) and ga.history[0].failed == 10
    assert np.all(np.diff(bests[1:]) <= 0)
    assert np.isfinite(bests[-1])


def test_all_nan_forever_has_no_best():
    ga = GeneticAlgorithm(box(-1, 1, 2), spec(population=5, termination={"generations": 3}))
    ga.run(lambda X: np.full(X.shape[0], np.nan))
    assert ga.best_x is None and ga.best_cost == np.inf


def test_history_numbers():
    ga = GeneticAlgorithm(box(-1, 1, 2), spec(population=4, termination={"generations": 1}))
    ga.tell(np.array([3.0, 1.0, np.nan, 2.0]))
    h = ga.history[0]
    assert (h.generation, h.best, h.mean, h.median, h.worst, h.evaluations, h.failed) == (0, 1.0, 2.0, 2.0, 3.0, 4, 1)
    assert ga.progress == pytest.approx(0.5)
    assert ga.history_array().shape == (1, len(HISTORY_FIELDS))


def test_termination_target_and_stagnation():
    ga = GeneticAlgorithm(box(-5, 5), spec(population=20, termination={"generations": 500, "target_cost": 0.01}))
    ga.run(sphere)
    assert ga.best_cost <= 0.01 and ga.generation < 500 and ga.progress == 1.0
    ga = GeneticAlgorithm(box(-5, 5), spec(population=20, termination={"generations": 500, "stagnation": 5}))
    progress = []
    ga.run(lambda X: np.ones(X.shape[0]), callback=lambda g, r: progress.append(g.progress))
    assert ga.generation == 5 and ga.done  # no strict improvement in generations 1..5
    # progress: generations done / 501, or the stagnation counter / 5 once that is further along
    assert progress == pytest.approx([1 / 501, 0.2, 0.4, 0.6, 0.8, 1.0])
    with pytest.raises(GfsError, match="finished"):
        ga.ask()


def test_tell_wrong_length():
    ga = GeneticAlgorithm(box(-1, 1, 2), GaSpec())
    with pytest.raises(SimulationError, match="expected 20 costs"):
        ga.tell(np.zeros(19))


def test_ranked_triangular_and_flat_run():
    s = spec(population=30, selection={"type": "ranked_triangular"}, crossover={"type": "flat"},
             termination={"generations": 150})
    ga = GeneticAlgorithm(box(-5.12, 5.12), s).run(sphere)
    assert ga.best_cost < 1e-4


# --------------------------------------------------------------------------------------------- reproducibility
def _history_no_time(ga):
    return [(h.generation, h.best, h.mean, h.median, h.worst, h.evaluations, h.failed) for h in ga.history]


def test_same_seed_same_run_other_seed_differs():
    def run(seed):
        return GeneticAlgorithm(mixed_space(), spec(termination={"generations": 20}, seed=seed)).run(mixed_cost)

    a, b, c = run(4), run(4), run(5)
    assert _history_no_time(a) == _history_no_time(b)
    np.testing.assert_array_equal(a.best_x, b.best_x)
    np.testing.assert_array_equal(a.population, b.population)
    assert not np.array_equal(a.population, c.population)


def test_seed_sequence_argument():
    ss = np.random.SeedSequence(9)
    a = GeneticAlgorithm(box(0, 1), GaSpec(), seed=ss.spawn(1)[0])
    b = GeneticAlgorithm(box(0, 1), GaSpec(), seed=np.random.SeedSequence(9).spawn(1)[0])
    np.testing.assert_array_equal(a.ask(), b.ask())
    assert not np.array_equal(a.ask(), GeneticAlgorithm(box(0, 1), GaSpec()).ask())


@pytest.mark.parametrize("via_file", [False, True])
def test_resume_is_bit_identical(tmp_path, via_file):
    s = spec(population=20, termination={"generations": 9}, seed=11)
    space = mixed_space()

    def noisy(X):  # NaNs exercise the NaN/inf paths through the state
        c = mixed_cost(X)
        c[X[:, 0] > 0.9] = np.nan
        return c

    full = GeneticAlgorithm(space, s)
    for _ in range(10):
        full.tell(noisy(full.ask()))
    assert full.done and len(full.history) == 10

    part = GeneticAlgorithm(space, s)
    for _ in range(4):
        part.tell(noisy(part.ask()))
    state = part.state_dict()
    if via_file:
        save_checkpoint(tmp_path / "ga.json", state)
        state = load_checkpoint(tmp_path / "ga.json")
    resumed = GeneticAlgorithm.from_state_dict(state)
    assert resumed.generation == 4 and resumed.spec == s and resumed.space == space
    for _ in range(6):
        resumed.tell(noisy(resumed.ask()))
    assert resumed.done
    assert _history_no_time(resumed) == _history_no_time(full)
    np.testing.assert_array_equal(resumed.population, full.population)
    np.testing.assert_array_equal(resumed.costs, full.costs)
    np.testing.assert_array_equal(resumed.best_x, full.best_x)
    assert resumed.best_cost == full.best_cost
    assert resumed._rng.bit_generator.state == full._rng.bit_generator.state


def test_state_dict_is_a_copy_and_rejects_garbage():
    ga = GeneticAlgorithm(box(0, 1), GaSpec())
    st = ga.state_dict()
    st["population"][:] = -1
    assert np.all(ga.population >= 0)
    with pytest.raises(SpecError, match="not a GA state"):
        GeneticAlgorithm.from_state_dict({"format": "other"})
    bad = ga.state_dict()
    del bad["rng"]
    with pytest.raises(SpecError, match="invalid GA state"):
        GeneticAlgorithm.from_state_dict(bad)


# --------------------------------------------------------------------------------------------- invariants


@settings(max_examples=40, deadline=None)
@given(
    st.integers(0, 4), st.integers(0, 9), st.integers(0, 9), st.integers(0, 4),
    st.sampled_from([{"type": "tournament", "k": 2}, {"type": "ranked_triangular"}]),
    st.sampled_from([{"type": "blx_alpha"}, {"type": "blx_alpha", "alpha": 1.0}, {"type": "flat"}]),
    st.integers(0, 2**31),
)
def test_engine_invariants_any_composition(e, c, m, i, selection, crossover, seed):
    m = min(m, c)
    if e + c + m + i < 2 or e >= e + c + m + i:
        i += 2
    s = spec(composition={"elites": e, "crossover": c, "mutated": m, "immigrants": i}, selection=selection,
             crossover=crossover, termination={"generations": 6}, seed=seed)
    space = mixed_space()
    ga = GeneticAlgorithm(space, s)
    rng = np.random.default_rng(seed)
    prev_best, prev_pop, prev_cost = np.inf, None, None
    while not ga.done:
        X = ga.ask()
        assert X.shape == (s.population if ga.generation == 0 else s.population - e, 6)
        space.check(ga.population)  # bounds, integral integer genes, finite
        if prev_pop is not None:  # elites are the previous generation's cheapest, with their cost
            order = np.argsort(prev_cost, kind="stable")[:e]
            np.testing.assert_array_equal(ga.population[:e], prev_pop[order])
            np.testing.assert_array_equal(ga.costs[:e], prev_cost[order])
        cost = mixed_cost(X)
        cost[rng.random(cost.size) < 0.3] = np.nan
        prev_pop, prev_cost = ga.population, ga.costs
        pending = np.isnan(prev_cost)
        np.testing.assert_array_equal(prev_pop[pending], X)
        prev_cost[pending] = np.where(np.isnan(cost), np.inf, cost)
        ga.tell(cost)
        assert ga.best_cost <= prev_best
        prev_best = ga.best_cost
    assert len(ga.history) == 7 and ga.evaluations == s.population + 6 * (s.population - e)
