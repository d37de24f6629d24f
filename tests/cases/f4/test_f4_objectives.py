"""The F-4 case's several objectives (``objectives:``): names checked with did-you-mean, each objective the
training conditions' metric aggregated as the cost aggregates it, the single cost unchanged beside them."""

from __future__ import annotations

import numpy as np
import pytest

from gfstool.cases.f4 import default_spec_path
from gfstool.errors import SpecError
from gfstool.experiment import load_experiment

SPEC = str(default_spec_path())


def problem(*overrides):
    """The spec trained on approach alone without the FV band (the shipped spec adds a family and the band)."""
    return load_experiment(SPEC, ["train.family=[]", "train.fv_band=null", *overrides]).load_case().problem()


def genomes(p, n=6, seed=0):
    X = p.space.sample(np.random.default_rng(seed), n)
    X[0] = p.initial()[0]
    return p.repair(X)


def test_unknown_objective_names_the_field_and_the_closest_name():
    with pytest.raises(SpecError) as err:
        problem("objectives=[Ts, overshot]")
    msg = str(err.value)
    assert "objectives" in msg and "did you mean 'overshoot'" in msg and "\n" not in msg.strip()
    with pytest.raises(SpecError, match="named twice"):
        problem("objectives=[Ts, Ts]")
    with pytest.raises(SpecError, match="at least 2"):
        problem("objectives=[Ts]")


def test_objectives_are_the_metrics_and_the_cost_is_unchanged():
    plain = problem()
    multi = problem("objectives=[Ts, overshoot, effort]")
    assert plain.objective_names == () and multi.objective_names == ("Ts", "overshoot", "effort")
    X = genomes(multi)
    a, b = plain.evaluate(X), multi.evaluate(X)
    assert np.array_equal(a["cost"], b["cost"])  # the thesis's cost, bit for bit
    assert not any(k.startswith("objective.") for k in a)
    assert np.array_equal(b["objective.Ts"], b["Ts"]) and np.array_equal(b["objective.overshoot"], b["overshoot"])
    # original = Ts alone: the cost is the Ts objective wherever the trace settled
    ok = np.isfinite(b["cost"])
    assert ok.any() and np.array_equal(b["cost"][ok], b["objective.Ts"][ok])
    # effort, independently: trapezoidal int |u| dt of the simulated input
    res = multi.simulate(X)
    u = np.abs(res.u[:, 0, :])
    effort = ((u[:, 1:] + u[:, :-1]) / 2 * np.diff(res.t)).sum(axis=1)
    fin = ~res.diverged[:, 0]
    assert np.allclose(b["objective.effort"][fin], effort[fin], rtol=1e-12, atol=0)
    assert np.isinf(b["objective.effort"][~fin]).all()


def test_objectives_aggregate_over_the_training_conditions_like_the_cost():
    p = problem("objectives=[Ts, effort]", "train.conditions=[approach, degraded]",
                "train.validation=[subsonic, supersonic]")
    X = genomes(p, 4)
    out = p.evaluate(X)
    m = p.simulate(X).metrics()
    assert np.array_equal(out["objective.Ts"], np.where(m.diverged.any(axis=1), np.inf, m.Ts.mean(axis=1)))
    assert np.array_equal(out["cost"], out["objective.Ts"])  # the original cost is mean Ts as well


def test_fv_band_becomes_a_named_constraint():
    p = problem("objectives=[Ts, effort]", "train.fv_band=0.02")
    assert p.violation_names == ("fv",)
    out = p.evaluate(genomes(p, 3))
    assert np.array_equal(out["violation.fv"], out["violation"])
