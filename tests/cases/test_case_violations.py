"""The constraint violations the cases report (``violation.<name>`` and their total ``violation``): the
two-cart breach depth (its death penalty is the thesis's J = inf, exactly) and the F-4 final-value band."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from gfstool.experiment import load_experiment

SPECS = Path(__file__).resolve().parents[2] / "specs"


def test_cart_breach_depth_and_its_death_penalty_is_the_thesis_cost():
    exp = load_experiment(str(SPECS / "cart.yaml"), ["plant.params.horizon=60"])
    problem = exp.load_case().problem()
    X = np.vstack([problem.initial(), problem.repair(problem.space.sample(np.random.default_rng(3), 11))])
    res = problem.evaluate(X)
    m = problem.metrics(X)
    v = res["violation"]
    np.testing.assert_array_equal(v, res["violation.breach"])
    assert ((v > 0) == m["breach"]).all() and m["breach"].any() and not m["breach"].all()
    L, tol = 100.0, 1e-3
    depth = np.maximum(np.maximum(m["x1_max"], m["x2_max"]) - (L + tol), 0.0)
    np.testing.assert_array_equal(v, depth)
    assert np.isfinite(res["cost"]).all()  # completed simulations: +inf is only for a failed one
    np.testing.assert_array_equal(np.where(v > 0, np.inf, res["cost"]), m["J"])  # ga.constraints: death


def test_f4_fv_band_violation_is_opt_in():
    exp = load_experiment(str(SPECS / "f4.yaml"), ["train.fv_band=null", "train.family=[]"])  # approach, no band
    problem = exp.load_case().problem()
    X = np.vstack([problem.initial(), problem.repair(problem.space.sample(np.random.default_rng(0), 3))])
    plain = problem.evaluate(X)
    assert not any(k.startswith("violation") for k in plain)
    banded = load_experiment(str(SPECS / "f4.yaml"), ["train.fv_band=0.005", "train.family=[]"]
                             ).load_case().problem().evaluate(X)
    np.testing.assert_array_equal(banded["cost"], plain["cost"])
    fv = plain["FV"]  # approach, the only training condition
    want = np.where(np.isfinite(fv), np.maximum(np.abs(fv - 1.0) - 0.005, 0.0), np.nan)
    np.testing.assert_allclose(banded["violation.fv"], want, rtol=0, atol=1e-15)
    np.testing.assert_array_equal(banded["violation"], banded["violation.fv"])
