"""NSGA-II behind the GA's ask/tell interface (gfstool.ga.nsga2): determinism, bit-identical resume through a
checkpoint, a mutually non-dominated front that equals pymoo's own sort, constraints, integer genes."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

import pymoo  # noqa: E402,F401  (the test extra installs it: missing, the suite fails instead of skipping)

from pymoo.util.nds.non_dominated_sorting import NonDominatedSorting  # noqa: E402

from gfstool.errors import SimulationError, SpecError  # noqa: E402
from gfstool.ga.checkpoint import checkpoint_text, from_jsonable  # noqa: E402
from gfstool.ga.nsga2 import Nsga2  # noqa: E402
from gfstool.ga.space import GeneSpace, from_bounds  # noqa: E402
from gfstool.pareto import dominates  # noqa: E402
from gfstool.spec.ga import GaSpec  # noqa: E402

SPACE = from_bounds({f"x{i}": (0, 1) for i in range(6)})


def zdt1(X):
    f1 = X[:, 0]
    g = 1 + 9 * X[:, 1:].mean(axis=1)
    return np.column_stack([f1, g * (1 - np.sqrt(f1 / g))])


def spec(seed=4, gens=15, pop=20):
    return GaSpec(population=pop, termination={"generations": gens}, seed=seed)


def run(opt, fn=zdt1):
    while not opt.done:
        opt.tell(fn(opt.ask()))
    return opt


def no_time(opt):
    h = opt.history_array()
    return np.delete(h, opt.history_fields.index("elapsed_s"), axis=1)


def reload(state):
    text = checkpoint_text(state)
    return from_jsonable(json.loads(text[text.index('"state":') + len('"state":'):-1]))


def test_budget_is_the_ga_budget():
    assert Nsga2(SPACE, spec(), objectives=("f1", "f2")).population.shape == (0, SPACE.size)
    o = run(Nsga2(SPACE, spec(), objectives=("f1", "f2")))
    assert o.evaluations == spec().budget() == 20 + 15 * 17
    assert o.generation == 15 and len(o.history) == 16 and o.progress == 1.0


def test_same_seed_same_front_other_seed_another():
    a = run(Nsga2(SPACE, spec(), objectives=("f1", "f2")))
    b = run(Nsga2(SPACE, spec(), objectives=("f1", "f2")))
    c = run(Nsga2(SPACE, spec(seed=5), objectives=("f1", "f2")))
    fa, fb, fc = a.front(), b.front(), c.front()
    assert np.array_equal(fa.X, fb.X) and np.array_equal(fa.F, fb.F)
    assert np.array_equal(no_time(a), no_time(b))
    assert not np.array_equal(fa.F, fc.F)


@pytest.mark.parametrize("stop", [0, 1, 7, 14])
def test_resume_from_a_checkpoint_is_bit_identical(stop):
    ref = run(Nsga2(SPACE, spec(), objectives=("f1", "f2")))
    o = Nsga2(SPACE, spec(), objectives=("f1", "f2"))
    for _ in range(stop + 1):
        o.tell(zdt1(o.ask()))
    back = Nsga2.from_state_dict(reload(o.state_dict()))
    assert np.array_equal(back.ask(), o.ask())  # the asked offspring are part of the state
    run(back)
    assert np.array_equal(back.front().X, ref.front().X) and np.array_equal(back.front().F, ref.front().F)
    assert np.array_equal(no_time(back), no_time(ref))
    assert np.array_equal(back.best_x, ref.best_x)


def test_tampered_algorithm_fails_its_checksum():
    o = Nsga2(SPACE, spec(gens=2), objectives=("f1", "f2"))
    o.tell(zdt1(o.ask()))
    st = o.state_dict()
    blob = bytearray(__import__("base64").b64decode(st["algorithm"]))
    blob[len(blob) // 2] ^= 1
    st["algorithm"] = __import__("base64").b64encode(bytes(blob)).decode()
    with pytest.raises(SpecError, match="SHA-256"):
        Nsga2.from_state_dict(st)
    with pytest.raises(SpecError, match="not an NSGA-II state"):
        Nsga2.from_state_dict({"format": "gfstool.ga.state/1"})


def test_front_is_mutually_non_dominated_and_equals_pymoos_sort():
    o = run(Nsga2(SPACE, spec(gens=25), objectives=("f1", "f2")))
    fr = o.front()
    assert fr.size >= 5
    for i in range(fr.size):
        for j in range(fr.size):
            assert not dominates(fr.F[i], fr.F[j])
    F = o.costs
    assert F.shape == (20, 2) and o.population.shape == (20, SPACE.size)
    first = NonDominatedSorting().do(F, only_non_dominated_front=True)
    assert sorted(map(tuple, F[first])) == sorted(map(tuple, fr.F))
    # the front's members are sorted by the first objective, the picked one is best_x
    assert np.all(np.diff(fr.F[:, 0]) >= 0)
    assert np.array_equal(o.best_x, fr.X[fr.picked]) and np.array_equal(o.best_cost, fr.F[fr.picked])


def test_constraints_are_pymoo_constraints_and_failures_never_on_the_front():
    def fn(X):
        F = zdt1(X)
        F[X[:, 2] > 0.9] = np.inf  # a failed simulation
        return F, np.maximum(0.3 - X[:, 0], 0.0)  # f1 >= 0.3

    o = Nsga2(SPACE, spec(gens=20), objectives=("f1", "f2"), constraints=("f1_min",))
    while not o.done:
        o.tell(*fn(o.ask()))
    fr = o.front()
    assert fr.size and np.all(fr.V == 0) and np.all(fr.F[:, 0] >= 0.3) and np.isfinite(fr.F).all()
    assert np.all(fr.X[:, 2] <= 0.9)
    assert o.history[-1].feasible > 0 and o.best_violation == 0.0


def test_integer_genes_and_repair():
    space = GeneSpace(np.array([0.0, 0.0, 0.0]), np.array([1.0, 1.0, 4.0]), np.array([False, False, True]),
                      ("a", "b", "k"))
    seen = []

    def repair(X):
        X = X.copy()
        X[:, :2] = np.sort(X[:, :2], axis=1)
        return X

    def fn(X):
        seen.append(X.copy())
        return np.column_stack([X[:, 0] + X[:, 2], (1 - X[:, 1]) + (4 - X[:, 2])])

    o = Nsga2(space, spec(gens=5), objectives=("f1", "f2"), repair=repair)
    while not o.done:
        o.tell(fn(o.ask()))
    X = np.concatenate(seen)
    assert np.array_equal(X[:, 2], np.round(X[:, 2])) and np.all(X[:, 0] <= X[:, 1])
    assert np.array_equal(o.front().X[:, 2], np.round(o.front().X[:, 2]))


def test_initial_genomes_are_generation_0():
    init = np.array([np.full(SPACE.size, 0.5), np.full(SPACE.size, 0.25)])
    o = Nsga2(SPACE, spec(), objectives=("f1", "f2"), initial=init)
    assert np.array_equal(o.ask()[:2], init)


def test_bad_settings_and_shapes():
    with pytest.raises(SpecError, match="at least 2 objectives"):
        Nsga2(SPACE, spec(), objectives=("f1",))
    with pytest.raises(SpecError, match="target_cost"):
        Nsga2(SPACE, GaSpec(termination={"target_cost": 0.1}), objectives=("f1", "f2"))
    with pytest.raises(SpecError, match="polish"):
        Nsga2(SPACE, GaSpec(polish={}), objectives=("f1", "f2"))
    with pytest.raises(SpecError, match="2 weight"):
        Nsga2(SPACE, spec(), objectives=("f1", "f2", "f3"), pick="weights=1,2")
    o = Nsga2(SPACE, spec(), objectives=("f1", "f2"))
    with pytest.raises(SimulationError, match=r"shape \(20, 2\)"):
        o.tell(np.zeros((20, 3)))
    with pytest.raises(SimulationError, match="violations"):
        o.tell(np.zeros((20, 2)), np.zeros(7))


def test_pick_changes_best_x_not_the_search():
    a = run(Nsga2(SPACE, spec(), objectives=("f1", "f2")))
    b = run(Nsga2(SPACE, spec(), objectives=("f1", "f2"), pick="weights=1,0"))
    assert np.array_equal(a.front().F, b.front().F)
    assert b.best_cost[0] == b.front().F[:, 0].min()
    c = Nsga2.from_state_dict(reload(a.state_dict()), pick="weights=0,1")
    assert c.best_cost[1] == a.front().F[:, 1].min() and str(c.pick) == "weights=0,1"


def test_nsga2_is_an_optimizer_with_the_stored_properties():
    from gfstool.ga.optimizer import Optimizer, StoredOptimizer

    o = Nsga2(SPACE, spec(gens=3), objectives=("f1", "f2"))
    assert isinstance(o, Optimizer) and isinstance(o, StoredOptimizer) and o.name == "nsga2"
    # the properties live once in StoredOptimizer: Nsga2 defines none of them itself
    for prop in ("done", "best_x", "best_violation", "generation", "evaluations", "elapsed_s", "polish_start",
                 "history"):
        assert prop not in Nsga2.__dict__, prop
    assert o.best_x is None and o.best_violation == math.inf and np.all(o.best_cost == math.inf)
    assert o.polish_start is None and o.history == () and o.generation == 0 and not o.done
    o.tell(zdt1(o.ask()))
    fr = o.front()
    assert np.array_equal(o.best_x, fr.X[fr.picked]) and o.best_violation == 0.0
    h = o.history[-1]
    assert [getattr(h, f) for f in o.history_fields] == list(o.history_array()[-1])
    assert isinstance(h.generation, int) and isinstance(h.front, int) and h.front == fr.size


def test_optimizer_run_with_an_executor_and_a_problem_dict_equals_ask_tell():
    from gfstool.ga.executor import SerialExecutor

    def problem(X):  # a Problem's evaluation dict: objective.<name> columns and the named violations
        F = zdt1(X)
        v = np.maximum(0.2 - X[:, 0], 0.0)
        return {"cost": F.sum(axis=1), "objective.f1": F[:, 0], "objective.f2": F[:, 1], "violation.f1_min": v,
                "violation": v}

    seen = []
    a = Nsga2(SPACE, spec(gens=6), objectives=("f1", "f2"), constraints=("f1_min",))
    a.run(problem, executor=SerialExecutor(chunk_size=7), callback=lambda opt, res: seen.append(opt.generation))
    b = Nsga2(SPACE, spec(gens=6), objectives=("f1", "f2"), constraints=("f1_min",))
    while not b.done:
        r = problem(b.ask())
        b.tell(np.column_stack([r["objective.f1"], r["objective.f2"]]), r["violation.f1_min"])
    assert seen == [1, 2, 3, 4, 5, 6, 6]
    assert np.array_equal(a.front().F, b.front().F) and np.array_equal(no_time(a), no_time(b))
    assert np.all(a.front().F[:, 0] >= 0.2)
