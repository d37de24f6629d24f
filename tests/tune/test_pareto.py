"""gfstool.pareto: non-domination (brute force and pymoo cross-checks), the knee and weights picks on known
fronts, pareto.csv round trip, --pick parsing."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st

from gfstool.errors import SpecError
from gfstool.pareto import Front, dominates, front_csv, knee_distances, nondominated, pick, read_front
from gfstool.spec.objectives import ObjectivesSpec, Pick, parse_pick

KNEE = Pick("knee")


def brute_front(F):
    return [i for i in range(len(F)) if np.isfinite(F[i]).all()
            and not any(dominates(F[j], F[i]) for j in range(len(F)) if np.isfinite(F[j]).all())]


@settings(max_examples=60, deadline=None)
@given(st.lists(st.tuples(st.integers(0, 5), st.integers(0, 5), st.integers(0, 5)), min_size=1, max_size=25))
@example([(1, 1, 1), (1, 1, 1), (0, 2, 1)])  # equal vectors do not dominate each other
def test_nondominated_is_the_brute_force_front(rows):
    F = np.array(rows, dtype=float)
    assert list(nondominated(F)) == brute_front(F)


def test_nondominated_agrees_with_pymoo_and_drops_failures():
    from pymoo.util.nds.non_dominated_sorting import NonDominatedSorting as nds  # the test extra has pymoo
    rng = np.random.default_rng(0)
    F = rng.random((60, 3))
    assert sorted(nondominated(F)) == sorted(nds().do(F, only_non_dominated_front=True))
    F[5] = [-1, -1, np.inf]  # a failed evaluation dominates nothing and is never on the front
    assert 5 not in nondominated(F)


def test_knee_of_zdt1_is_at_a_quarter():
    # f2 = 1 - sqrt(f1) on [0, 1]: the farthest from the line f1 + f2 = 1 is where sqrt(f1) - f1 peaks, f1 = 1/4
    f1 = np.linspace(0, 1, 101)
    F = np.column_stack([f1, 1 - np.sqrt(f1)])
    assert pick(F, KNEE) == 25
    # scale and shift do not move it (the front is normalised first)
    assert pick(F * [3.0, 100.0] + [7.0, -2.0], KNEE) == 25


def test_knee_on_a_hand_made_three_objective_front():
    F = np.array([[1, 0, 0], [0, 1, 0], [0, 0, 1], [0.5, 0.5, 0.0], [0.3, 0.3, 0.3], [0.2, 0.2, 0.5]], float)
    d = knee_distances(F)
    assert pick(F, KNEE) == 4  # sum 0.9, the farthest below the plane sum f = 1
    assert np.allclose(d[:4], 0.0) and d[4] == pytest.approx(0.1 / np.sqrt(3))
    # a concave point lies above the plane: never the knee while a convex one exists
    G = np.vstack([F, [0.5, 0.5, 0.5]])
    assert knee_distances(G)[-1] < 0 and pick(G, KNEE) == 4


def test_knee_is_the_least_normalised_sum():
    # the plane through the normalised extremes is sum f = 1: the knee is the equal-weights member
    rng = np.random.default_rng(1)
    G = rng.random((40, 3))
    assert pick(G, KNEE) == pick(G, parse_pick("weights=1,1,1"))
    F = np.array([[0.0, 0.0, 1.0], [1.0, 1.0, 0.0]])
    assert pick(F, KNEE) == 0
    assert pick(np.array([[2.0, 3.0]]), KNEE) == 0
    assert pick(np.array([[1.0, 1.0], [1.0, 1.0]]), KNEE) == 0  # ties: the lowest index


def test_weights_pick_the_least_normalised_weighted_sum():
    F = np.array([[0.0, 10.0], [1.0, 5.0], [4.0, 0.0]])
    assert pick(F, parse_pick("weights=1,0")) == 0
    assert pick(F, parse_pick("weights=0,1")) == 2
    assert pick(F, parse_pick("weights=1,1")) == 1  # normalised (0.25, 0.5) sums 0.75 < 1
    with pytest.raises(ValueError, match="2 objectives"):
        pick(F, parse_pick("weights=1,1,1"))


@pytest.mark.parametrize("text, msg", [
    ("kne", "did you mean 'knee'"), ("weights=1,x", "must be numbers"), ("weights=-1,2", ">= 0"),
    ("weights=0,0", "not all 0"), ("weights=1,2,3", "3 weight"),
])
def test_bad_pick_is_one_line(text, msg):
    with pytest.raises(SpecError, match=msg) as err:
        parse_pick(text, 2)
    assert "\n" not in str(err.value) and str(err.value).startswith("--pick")


def test_objectives_spec_shorthand_and_checks():
    assert ObjectivesSpec.model_validate(["Ts", "effort"]).names == ["Ts", "effort"]
    with pytest.raises(ValueError, match="named twice"):
        ObjectivesSpec.model_validate(["Ts", "Ts"])
    with pytest.raises(ValueError, match="weight"):
        ObjectivesSpec.model_validate({"names": ["Ts", "effort"], "pick": "weights=1"})


def test_pareto_csv_round_trip(tmp_path):
    fr = Front(np.array([[0.1, 2.0], [0.3, 1.0]]), np.array([[1.0, 0.1 + 0.2], [2.0, np.inf]]), np.zeros(2),
               ("Ts", "effort"), ("a", "b"), 1, "knee")
    p = tmp_path / "pareto.csv"
    p.write_text(front_csv(fr))
    back = read_front(p)
    assert back["members"] == ["member-00", "member-01"] and back["picked"] == 1
    assert back["objectives"] == ("Ts", "effort") and back["genes"] == ("a", "b")
    assert np.array_equal(back["F"], fr.F) and np.array_equal(back["X"], fr.X)  # repr floats: exact
