"""Scenario aggregates: CVaR against the Rockafellar-Uryasev minimisation, limits, errors."""

import math

import numpy as np
import pytest
from hypothesis import example, given
from hypothesis import strategies as st

from gfstool.errors import SpecError
from gfstool.metrics.aggregate import aggregate, cvar, parse_aggregate, summarize

finite = st.floats(-1e6, 1e6, allow_nan=False)
scenario_values = st.lists(finite, min_size=1, max_size=12)
alphas = st.floats(1e-3, 1.0)


def cvar_by_minimisation(values: list[float], alpha: float) -> float:
    """CVaR_alpha = min_t t + sum(max(v - t, 0)) / (alpha n): the minimum is attained at one of the values."""
    n = len(values)
    return min(t + sum(max(v - t, 0.0) for v in values) / (alpha * n) for t in values)


@given(scenario_values, alphas)
@example([0.0, 1.0, 2.0, 3.0, 4.0], 0.3)  # k = 1.5: one full value and half the next
def test_cvar_matches_the_minimisation_formula(values, alpha):
    ours = float(cvar(np.array(values), alpha))
    ref = cvar_by_minimisation(values, alpha)
    # both sum at most n terms of size <= 1e6 / (alpha n): a few ulps of the largest term
    scale = max(abs(v) for v in values) / alpha
    assert abs(ours - ref) <= 1e-12 * scale + 1e-300


@given(scenario_values)
def test_cvar_limits_are_the_mean_and_the_worst(values):
    v = np.array(values)
    assert math.isclose(float(cvar(v, 1.0)), float(v.mean()), rel_tol=1e-12, abs_tol=1e-6)
    assert float(cvar(v, 1.0 / len(values))) == pytest.approx(float(v.max()), rel=1e-12, abs=1e-6)


def test_named_aggregates_over_the_last_axis():
    values = np.array([[1.0, 5.0, 3.0, 7.0], [0.0, 0.0, 0.0, 8.0]])
    np.testing.assert_array_equal(aggregate(values, "mean"), [4.0, 2.0])
    np.testing.assert_array_equal(aggregate(values, "worst"), [7.0, 8.0])
    np.testing.assert_array_equal(aggregate(values, "max"), [7.0, 8.0])
    np.testing.assert_array_equal(aggregate(values, "sum"), [16.0, 8.0])
    np.testing.assert_array_equal(aggregate(values, "cvar:0.5"), [6.0, 4.0])
    report = summarize(values, alpha=0.25)
    np.testing.assert_array_equal(report["cvar"], [7.0, 8.0])


def test_infinity_propagates_without_nan():
    values = np.array([1.0, math.inf, 2.0, 3.0])
    assert aggregate(values, "mean") == math.inf
    assert aggregate(values, "cvar:0.25") == math.inf
    # the worst 25 % of [1, 2, 3, 4] excludes nothing infinite
    assert aggregate(np.array([1.0, 2.0, 3.0, 4.0]), "cvar:0.25") == 4.0


@pytest.mark.parametrize("name", ["median", "cvar", "cvar:0", "cvar:1.5", "cvar:-0.1", "cvar:x"])
def test_bad_names_are_spec_errors(name):
    with pytest.raises(SpecError, match="aggregate"):
        parse_aggregate(name)


def test_empty_scenario_set_is_an_error():
    with pytest.raises(SpecError, match="empty"):
        aggregate(np.zeros((3, 0)), "mean")
