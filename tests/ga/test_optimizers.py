"""Every optimizer behind ``ga.optimizer``: the protocol, the spec field, determinism, resume through a
checkpoint file bit for bit, the bounds, the budget, Deb's rules, and a known optimum within a stated budget."""

from __future__ import annotations

import math
import typing

import numpy as np
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st

from gfstool.errors import GfsError, SpecError
from gfstool.ga import GeneSpace, GeneticAlgorithm, from_bounds, load_checkpoint, save_checkpoint
from gfstool.ga.batch import deb_values
from gfstool.ga.cma import CmaEs, decode, encode
from gfstool.ga.optimizer import Optimizer
from gfstool.ga.optimizers import REGISTRY, make_optimizer, optimizer_class, restore_optimizer
from gfstool.spec.base import validate
from gfstool.spec.ga import GaSpec

NAMES = ("ga", "shade", "cmaes", "pso")
NEW = ("shade", "cmaes", "pso")


def spec(**kw):
    return validate(GaSpec, kw)


def mixed_space():
    # real, integer (rule-like) and fixed genes together
    return from_bounds({"a": (0, 1), "b": (-2, 2), "r0": (0, 2), "r1": (0, 2), "r2": (0, 4), "c": (3, 3)},
                       integer=["r0", "r1", "r2"])


def mixed_problem(X):
    """Minimum 0 at (0.3, 1.0, 1, 0, 3, 3) with a constraint b <= 1.1 and NaN (failed) where a > 0.95."""
    c = (X[:, 0] - 0.3) ** 2 + (X[:, 1] - 1.0) ** 2 + (X[:, 2] != 1) + (X[:, 3] != 0) + (X[:, 4] != 3)
    c[X[:, 0] > 0.95] = np.nan
    return c, np.maximum(X[:, 1] - 1.1, 0.0)


def sphere(X):
    return ((X - 0.5) ** 2).sum(axis=1)


def rosenbrock(X):
    return (100.0 * (X[:, 1:] - X[:, :-1] ** 2) ** 2 + (1.0 - X[:, :-1]) ** 2).sum(axis=1)


def drive(opt, fn, steps=None):
    k = 0
    while not opt.done and (steps is None or k < steps):
        out = fn(opt.ask())
        opt.tell(*out) if isinstance(out, tuple) else opt.tell(out)
        k += 1
    return opt


def comparable(state):
    """A state with the wall-clock fields (the only non-reproducible ones) zeroed."""
    s = dict(state)
    s["elapsed_s"] = 0.0
    s["history"] = [r[:6] + [0.0] + r[7:] for r in s["history"]]
    return s


def assert_same_state(a, b, path="state"):
    if isinstance(a, dict):
        assert isinstance(b, dict) and set(a) == set(b), path
        for k in a:
            assert_same_state(a[k], b[k], f"{path}.{k}")
    elif isinstance(a, (list, tuple)):
        assert isinstance(b, (list, tuple)) and len(a) == len(b), path
        for i, (x, y) in enumerate(zip(a, b)):
            assert_same_state(x, y, f"{path}[{i}]")
    elif isinstance(a, np.ndarray):
        assert isinstance(b, np.ndarray) and a.dtype == b.dtype, path
        np.testing.assert_array_equal(a, b, err_msg=path)
    elif isinstance(a, float) and math.isnan(a):
        assert isinstance(b, float) and math.isnan(b), path
    else:
        assert type(a) is type(b) and a == b, (path, a, b)


# ------------------------------------------------------------------------------------------ protocol, spec
def test_every_optimizer_is_an_optimizer_and_the_spec_lists_them():
    field = GaSpec.model_fields["optimizer"].annotation
    # the single-cost optimizers; nsga2 is the spec's name for several objectives (gfstool.pareto builds it)
    assert tuple(REGISTRY) == NAMES and typing.get_args(field) == NAMES + ("nsga2",)
    for name, cls in REGISTRY.items():
        assert issubclass(cls, Optimizer) and cls.name == name
    assert isinstance(GeneticAlgorithm(mixed_space()), Optimizer)


def test_default_is_the_thesis_ga_and_thesis_true_forces_it():
    assert type(make_optimizer(mixed_space())) is GeneticAlgorithm
    s = spec(optimizer="cmaes", constraints="feasibility", polish={"fraction": 0.2}, thesis=True)
    assert (s.optimizer, s.constraints, s.polish) == ("ga", "death", None)
    assert type(make_optimizer(mixed_space(), s)) is GeneticAlgorithm


def test_unknown_optimizer_names_the_closest():
    with pytest.raises(SpecError, match=r"optimizer: unknown value 'cmaess' \(did you mean 'cmaes'\?\)"):
        spec(optimizer="cmaess")
    with pytest.raises(SpecError, match=r"unknown optimizer 'psoo' \(did you mean 'pso'\?\)"):
        optimizer_class("psoo")
    with pytest.raises(SpecError, match=r"unknown key 'sigma' \(did you mean 'sigma0'\?\)"):
        spec(optimizer="cmaes", cmaes={"sigma": 0.2})


# ------------------------------------------------------------------------------------------ determinism, resume
@pytest.mark.parametrize("name", NAMES)
@pytest.mark.parametrize("mode", ["death", "feasibility+polish"])
def test_same_seed_same_history_other_seed_other(name, mode):
    extra = {"constraints": "feasibility", "polish": {"fraction": 0.2}} if mode != "death" else {}
    s = spec(optimizer=name, termination={"generations": 15}, seed=4, **extra)
    a = drive(make_optimizer(mixed_space(), s), mixed_problem)
    b = drive(make_optimizer(mixed_space(), s), mixed_problem)
    assert_same_state(comparable(a.state_dict()), comparable(b.state_dict()))
    c = drive(make_optimizer(mixed_space(), s, seed=5), mixed_problem)
    assert not np.array_equal(a.history_array()[:, 1], c.history_array()[:, 1])


@pytest.mark.parametrize("name", NAMES)
@pytest.mark.parametrize("mode", ["death", "feasibility+polish"])
@pytest.mark.parametrize("k", [1, 6])
def test_resume_from_checkpoint_file_is_bit_identical(name, mode, k, tmp_path):
    extra = {"constraints": "feasibility", "polish": {"fraction": 0.3}} if mode != "death" else {}
    s = spec(optimizer=name, termination={"generations": 12}, seed=2, **extra)
    ref = drive(make_optimizer(mixed_space(), s, initial=np.array([[0.5, 0.0, 0, 0, 0, 3]])), mixed_problem)
    cut = drive(make_optimizer(mixed_space(), s, initial=np.array([[0.5, 0.0, 0, 0, 0, 3]])), mixed_problem, k)
    assert not cut.done
    save_checkpoint(tmp_path / "ck.json", cut.state_dict())
    del cut
    res = drive(restore_optimizer(load_checkpoint(tmp_path / "ck.json")), mixed_problem)
    assert type(res) is type(ref)
    assert_same_state(comparable(res.state_dict()), comparable(ref.state_dict()))
    assert res.best_cost == ref.best_cost and np.array_equal(res.best_x, ref.best_x)


def test_cmaes_resume_across_a_restart(tmp_path):
    # a flat cost stops each CMA-ES run after ~10 + 30 G / lambda generations (tolfun): several restarts
    s = spec(optimizer="cmaes", termination={"generations": 60}, seed=3)
    flat = lambda X: np.zeros(X.shape[0])  # noqa: E731
    ref = drive(make_optimizer(mixed_space(), s), flat)
    assert ref.restarts >= 2
    cut = drive(make_optimizer(mixed_space(), s), flat, 30)
    assert 1 <= cut.restarts < ref.restarts
    save_checkpoint(tmp_path / "ck.json", cut.state_dict())
    res = drive(restore_optimizer(load_checkpoint(tmp_path / "ck.json")), flat)
    assert_same_state(comparable(res.state_dict()), comparable(ref.state_dict()))


@pytest.mark.parametrize("integer", [False, True])
def test_cmaes_instance_state_round_trips_exactly(integer, tmp_path):
    space = mixed_space() if integer else GeneSpace(np.zeros(4), np.ones(4))
    opt = drive(make_optimizer(space, spec(optimizer="cmaes", seed=1)), lambda X: (X ** 2).sum(1), 7)
    inner = opt._cma
    save_checkpoint(tmp_path / "c.json", {"cma": encode(inner)})
    back = decode(load_checkpoint(tmp_path / "c.json")["cma"], opt._rng)
    assert type(back) is type(inner)

    def fields(o):
        out = {}
        for k, v in vars(o).items():
            if k == "_rng":
                continue
            out[k] = fields(v) if hasattr(v, "__dict__") and not isinstance(v, np.ndarray) else v
        return out

    a, b = fields(inner), fields(back)
    assert_same_state(a, b)
    for k in a:  # numpy scalar types stay numpy scalar types (0-d arithmetic differs on edge cases)
        assert type(a[k]) is type(b[k]), k


@pytest.mark.parametrize("name", ["shade", "pso"])
def test_more_seeds_than_the_population_is_an_error(name):
    with pytest.raises(SpecError, match="4 initial genomes do not fit in a population of 3"):
        make_optimizer(GeneSpace(np.zeros(2), np.ones(2)), spec(optimizer=name, population=3),
                       initial=np.full((4, 2), 0.5))


def test_state_of_another_optimizer_is_refused():
    st_ = make_optimizer(mixed_space(), spec(optimizer="pso")).state_dict()
    with pytest.raises(SpecError, match="not a shade optimizer state"):
        optimizer_class("shade").from_state_dict(st_)
    with pytest.raises(SpecError, match="not an optimizer state"):
        restore_optimizer({"format": "nope"})
    bad = dict(st_, algo={})
    with pytest.raises(SpecError, match="invalid pso optimizer state: KeyError"):
        restore_optimizer(bad)


# ------------------------------------------------------------------------------------------ bounds, budget
spaces = st.integers(1, 6).flatmap(lambda G: st.tuples(
    st.lists(st.floats(-50, 50, allow_nan=False), min_size=G, max_size=G),
    st.lists(st.floats(0, 20, allow_nan=False), min_size=G, max_size=G),
    st.lists(st.sampled_from(["real", "int", "fixed"]), min_size=G, max_size=G)))


def make_space(lo, width, kinds):
    lo = np.array(lo)
    width = np.array(width)
    integer = np.array([k == "int" for k in kinds])
    lo = np.where(integer, np.round(lo), lo)
    width = np.where(integer, np.maximum(np.round(width), 1.0), width)
    width = np.where(np.array([k == "fixed" for k in kinds]), 0.0, width)
    return GeneSpace(lo, lo + width, integer)


@given(spaces, st.sampled_from(NEW), st.integers(0, 2**16), st.sampled_from(["death", "feasibility"]))
@example(([0.0], [0.0], ["fixed"]), "cmaes", 0, "death")
@example(([0.0, -3.0], [1.0, 1.0], ["int", "int"]), "cmaes", 1, "feasibility")
@example(([1e-300, 5.0], [1e-300, 3.0], ["real", "real"]), "shade", 2, "death")
@settings(max_examples=40, deadline=None)
def test_every_proposal_is_inside_the_bounds_and_the_budget_is_exact(sp, name, seed, mode):
    space = make_space(*sp)
    s = spec(optimizer=name, population=10, termination={"generations": 8}, seed=seed, constraints=mode)
    opt = make_optimizer(space, s)
    rng = np.random.default_rng(seed)
    while not opt.done:
        X = opt.ask()
        assert X.shape[0] >= 1
        space.check(X)  # raises naming the gene on a value out of range or non-integral
        c = rng.random(X.shape[0])
        c[rng.random(X.shape[0]) < 0.2] = np.inf  # failed evaluations
        opt.tell(c, np.maximum(rng.random(X.shape[0]) - 0.7, 0.0))
    free = (space.upper > space.lower).any()
    assert opt.evaluations == (s.budget() if free or name != "cmaes" else 1)
    assert opt.history[-1].evaluations == opt.evaluations
    assert opt.progress == 1.0
    with pytest.raises(GfsError, match="finished"):
        opt.ask()


@pytest.mark.parametrize("name", NEW)
def test_repair_is_applied_and_its_output_checked(name):
    space = GeneSpace(np.zeros(3), np.ones(3))
    sort = lambda X: np.sort(X, axis=1)  # noqa: E731  (an ordering repair, like MF points)
    opt = make_optimizer(space, spec(optimizer=name, termination={"generations": 5}), repair=sort)
    while not opt.done:
        X = opt.ask()
        assert (np.diff(X, axis=1) >= 0).all()
        opt.tell(sphere(X))
    with pytest.raises(SpecError, match="repaired genome row 0"):  # the first batch is repaired when proposed
        make_optimizer(space, spec(optimizer=name), repair=lambda X: X + 2.0)


def test_budget_with_polish_and_target_and_stagnation():
    for name in NEW:
        s = spec(optimizer=name, termination={"generations": 20}, polish={"fraction": 0.25})
        opt = drive(make_optimizer(GeneSpace(np.zeros(3), np.ones(3)), s), sphere)
        assert opt.evaluations <= s.budget() and opt.polish_start is not None
        main = [h for h in opt.history if h.generation < opt.polish_start]
        assert main[-1].evaluations == s.budget() - round(0.25 * s.budget())
        t = drive(make_optimizer(GeneSpace(np.zeros(3), np.ones(3)),
                                 spec(optimizer=name, termination={"generations": 20, "target_cost": 0.05})), sphere)
        assert t.best_cost <= 0.05 and t.evaluations < s.budget() and t.polish_start is None
        flat = drive(make_optimizer(GeneSpace(np.zeros(3), np.ones(3)),
                                    spec(optimizer=name, termination={"generations": 20, "stagnation": 3})),
                     lambda X: np.ones(X.shape[0]))
        assert len(flat.history) == 4  # generation 0 sets the best; 3 generations without improvement


# ------------------------------------------------------------------------------------------ Deb's rules
def test_deb_values_sort_as_debs_rules():
    c = np.array([3.0, 1.0, 2.0, np.inf, 0.5, 9.0])
    v = np.array([0.0, 0.0, 0.5, np.inf, 0.2, 0.0])
    order = np.argsort(deb_values(c, v), kind="stable")
    assert order.tolist() == [1, 0, 5, 4, 2, 3]
    assert np.argsort(deb_values(c[[2, 4]], v[[2, 4]])).tolist() == [1, 0]  # none feasible: by violation


@pytest.mark.parametrize("name", NEW)
def test_feasibility_mode_ends_feasible_on_the_constraint_edge(name):
    # sphere around 2 with x0 <= 1: the optimum (1, 2, 2, 2) lies on the edge, as the two-cart optimum on the wall
    space = GeneSpace(np.full(4, -2.0), np.full(4, 3.0))

    def problem(X):
        return ((X - 2.0) ** 2).sum(axis=1), np.maximum(X[:, 0] - 1.0, 0.0)

    opt = drive(make_optimizer(space, spec(optimizer=name, constraints="feasibility", population=20,
                                           termination={"generations": 100}, seed=1)), problem)
    assert opt.best_violation == 0.0
    assert opt.best_cost == pytest.approx(1.0, abs=0.02)
    assert opt.best_x[0] <= 1.0


# ------------------------------------------------------------------------------------------ known optima
@pytest.mark.parametrize("name,tol", [("shade", 1e-2), ("cmaes", 1e-8), ("pso", 1e-2)])
def test_sphere_5d_within_870_evaluations(name, tol):
    # the thesis budget (20 + 50 x 17); every seed of 5
    for seed in range(5):
        opt = drive(make_optimizer(GeneSpace(np.full(5, -5.12), np.full(5, 5.12)), spec(optimizer=name, seed=seed)),
                    sphere)
        assert opt.evaluations == 870
        assert opt.best_cost < tol, (seed, opt.best_cost)


@pytest.mark.parametrize("name,tol", [("shade", 1e-3), ("cmaes", 1e-10), ("pso", 2.0)])
def test_rosenbrock_5d_within_3420_evaluations(name, tol):
    # 20 + 200 x 17 evaluations; the GA reaches about 2.5 here (docs/ga.md), SHADE and CMA-ES far lower
    for seed in range(3):
        opt = drive(make_optimizer(GeneSpace(np.full(5, -2.048), np.full(5, 2.048)),
                                   spec(optimizer=name, seed=seed, termination={"generations": 200})), rosenbrock)
        assert opt.best_cost < tol, (seed, opt.best_cost)
        if name == "cmaes":
            np.testing.assert_allclose(opt.best_x, 1.0, atol=1e-4)


@pytest.mark.parametrize("name", NEW)
def test_integer_genes_found(name):
    opt = drive(make_optimizer(mixed_space(), spec(optimizer=name, termination={"generations": 30}, seed=0)),
                mixed_problem)
    np.testing.assert_array_equal(opt.best_x[2:], [1, 0, 3, 3])
    assert opt.best_cost < 1e-2
