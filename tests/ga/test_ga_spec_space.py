"""GaSpec validation and defaults; GeneSpace validation and sampling."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from gfstool.errors import SpecError
from gfstool.ga.space import GeneSpace, concat, from_bounds
from gfstool.spec.base import validate
from gfstool.spec.ga import GaSpec, scaled_composition
from gfstool.spec.yamlload import load_yaml


def test_defaults_are_the_thesis():
    s = GaSpec()
    assert s.population == 20
    assert (s.composition.elites, s.composition.crossover, s.composition.mutated, s.composition.immigrants) == (
        3, 10, 5, 2)
    assert s.selection.type == "tournament" and s.selection.k == 3
    assert s.crossover.type == "blx_alpha" and s.crossover.alpha is None
    assert s.rule_crossover.points == 2
    assert (s.mutation.b, s.mutation.genes, s.rule_mutation.genes) == (1.5, 2, 1)
    assert (s.termination.generations, s.termination.target_cost, s.termination.stagnation) == (50, None, None)
    assert s.seed == 1


@pytest.mark.parametrize(
    "P, expected",
    [(20, (3, 10, 5, 2)), (10, (2, 4, 3, 1)), (40, (6, 20, 10, 4)), (50, (8, 24, 13, 5)), (4, (1, 2, 1, 0)),
     (2, (1, 1, 0, 0))],
)
def test_population_only_scales_thesis_proportions(P, expected):
    c = GaSpec(population=P).composition if P >= 3 else scaled_composition(P)
    assert (c.elites, c.crossover, c.mutated, c.immigrants) == expected


@settings(max_examples=100, deadline=None)
@given(st.integers(2, 2000))
def test_scaled_composition_always_valid(P):
    c = scaled_composition(P)
    assert c.total == P and c.elites >= 1 and c.mutated <= c.crossover and min(c.crossover, c.immigrants) >= 0


def test_composition_only_sets_population():
    s = GaSpec(composition={"elites": 2, "crossover": 6, "mutated": 2, "immigrants": 0})
    assert s.population == 10


def test_composition_must_sum_to_population(tmp_path):
    f = tmp_path / "ga.yaml"
    f.write_text("population: 20\ncomposition:\n  elites: 3\n  crossover: 10\n  mutated: 5\n  immigrants: 3\n")
    data, lines = load_yaml(f)
    with pytest.raises(SpecError, match=r"3 \+ 10 \+ 5 \+ 3 = 21, but population is 20") as e:
        validate(GaSpec, data, lines)
    assert str(e.value).startswith(f"{f}:2: composition: ")
    f.write_text("population: 20\nselection:\n  type: tournament\n  k: 30\n")
    with pytest.raises(SpecError) as e:
        validate(GaSpec, *load_yaml(f))
    assert str(e.value) == f"{f}:4: selection.k: tournament size 30 cannot exceed population (20)"


@pytest.mark.parametrize(
    "data, match",
    [
        ({"composition": {"elites": 1, "crossover": 2, "mutated": 3, "immigrants": 0}}, r"composition.mutated: mutated \(3\) cannot exceed"),
        ({"population": 3, "composition": {"elites": 3, "crossover": 0, "mutated": 0, "immigrants": 0}},
         r"composition.elites: elites \(3\) must be smaller"),
        ({"population": 2, "selection": {"type": "tournament", "k": 3}}, r"selection.k: tournament size 3 cannot exceed"),
        ({"selection": {"type": "roulette"}}, "selection"),
        ({"crossover": {"type": "blx_alpha", "alpha": -0.1}}, "crossover.blx_alpha.alpha|crossover.alpha"),
        ({"mutation": {"type": "non_uniform", "bb": 1}}, "bb"),
        ({"termination": {"generations": -1}}, "termination.generations"),
        ({"population": 1}, "population"),
    ],
)
def test_invalid_specs(data, match):
    with pytest.raises(SpecError, match=match):
        validate(GaSpec, data)


def test_discriminated_choices():
    s = validate(GaSpec, {"selection": {"type": "ranked_triangular"}, "crossover": {"type": "flat"}})
    assert s.selection.type == "ranked_triangular" and s.crossover.type == "flat"
    assert validate(GaSpec, {"crossover": {"type": "blx_alpha", "alpha": 0.5}}).crossover.alpha == 0.5


def test_spec_round_trips_through_dump():
    s = validate(GaSpec, {"population": 30, "selection": {"type": "tournament", "k": 4}, "seed": 7})
    assert validate(GaSpec, s.model_dump(mode="json")) == s


# ------------------------------------------------------------------------------------------------ space
def test_space_validation():
    with pytest.raises(SpecError, match="'b': lower bound 2.0 exceeds upper bound 1.0"):
        GeneSpace(np.array([0.0, 2.0]), np.array([1.0, 1.0]), names=("a", "b"))
    with pytest.raises(SpecError, match="must be finite"):
        GeneSpace(np.array([0.0]), np.array([np.inf]))
    with pytest.raises(SpecError, match="whole numbers"):
        GeneSpace(np.array([0.0]), np.array([2.5]), np.array([True]))
    with pytest.raises(SpecError, match="duplicate"):
        GeneSpace(np.zeros(2), np.ones(2), names=("a", "a"))
    with pytest.raises(SpecError, match="2 lower bounds but 3"):
        GeneSpace(np.zeros(2), np.ones(3))


def test_space_arrays_read_only_and_named():
    lo = np.zeros(3)
    s = GeneSpace(lo, np.ones(3))
    lo[0] = 5  # the space keeps its own copy
    assert s.lower[0] == 0 and s.names == ("g0", "g1", "g2") and s.size == 3
    with pytest.raises(ValueError):
        s.lower[0] = 1


def test_sample_bounds_and_integers():
    s = from_bounds({"c": (45, 55), "r0": (0, 2), "r1": (0, 2), "fixed": (1, 1)}, integer=["r0", "r1"])
    X = s.sample(np.random.default_rng(0), 3000)
    assert X.shape == (3000, 4)
    assert X[:, 0].min() >= 45 and X[:, 0].max() <= 55 and X[:, 0].mean() == pytest.approx(50, abs=0.2)
    np.testing.assert_array_equal(np.unique(X[:, 1]), [0, 1, 2])
    assert np.all(X[:, 3] == 1)
    s.check(X)


def test_check_names_bad_gene():
    s = from_bounds({"a": (0, 1), "r": (0, 3)}, integer=["r"])
    with pytest.raises(SpecError, match="row 1: integer gene 'r' = 1.5"):
        s.check(np.array([[0.5, 1.0], [0.5, 1.5]]))
    with pytest.raises(SpecError, match="gene 'a' = 2.0"):
        s.check(np.array([[2.0, 1.0]]))


def test_concat():
    a = from_bounds({"x": (0, 1)})
    b = from_bounds({"r": (0, 4)}, integer=["r"])
    s = concat(a, b)
    assert s.names == ("x", "r") and s.integer.tolist() == [False, True] and s.upper.tolist() == [1, 4]
    assert GeneSpace.from_dict(s.to_dict()) == s
    with pytest.raises(SpecError, match="duplicate"):
        concat(a, a)
