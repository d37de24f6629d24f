"""gfstool.sim.ode_exact's shortcuts: a tune computes only the metrics its cost reads (``needed``), and the
sub-step work that provably finds nothing is skipped. Cross-checked against the full computation: the same
costs, metrics and failures bit for bit."""

from __future__ import annotations

import numpy as np
import yaml
from hypothesis import example, given, settings
from hypothesis import strategies as st

from gfstool.cases.ode.model import OdeLoop
from gfstool.cases.ode.study import OdeProblem
from gfstool.experiment import load_experiment
from gfstool.sim import ode_exact as oe
from gfstool.sim.ode_engine import exact_needs

DC = "examples/dc_motor.yaml"


def _problem(tmp_path, repo, **cost):
    with open(repo / DC) as fh:
        data = yaml.safe_load(fh)
    data["cost"] = {**data["cost"], **cost}
    p = tmp_path / "spec.yaml"
    p.write_text(yaml.safe_dump(data, sort_keys=False))
    return OdeProblem(load_experiment(str(p)).load_case().spec)


def _population(prob, n=8, seed=3):
    X = np.random.default_rng(seed).uniform(prob.space.lower, prob.space.upper, (n, prob.space.lower.size))
    return prob.repair(X)


def _compare(prob, X):
    full = prob.run(X)  # every metric
    part = prob.run(X, needed=prob.spec.cost.terms)
    np.testing.assert_array_equal(part.cost, full.cost)
    np.testing.assert_array_equal(part.trace_cost, full.trace_cost)
    for k in list(prob.spec.cost.terms) + ["overshoot", "settling_time", "max_error", "final_error", "failed"]:
        np.testing.assert_array_equal(part.metrics[k], full.metrics[k], err_msg=k)
    np.testing.assert_array_equal(part.loop.t_fail, full.loop.t_fail)
    np.testing.assert_array_equal(part.loop.reason, full.loop.reason)
    return full, part


def test_needed_metrics_give_the_same_cost_bit_for_bit(tmp_path, repo):
    prob = _problem(tmp_path, repo)
    X = _population(prob)
    full, part = _compare(prob, X)
    # what the cost does not read is not computed (nan), and is computed by default
    for k in ("ise", "itae", "max_abs.theta", "max_abs.i"):
        assert np.isnan(part.metrics[k]).all(), k
        assert np.isfinite(full.metrics[k]).all() and (full.metrics[k] > 0).all(), k
    # evaluate (the tune's call) is the needed run
    ev = prob.evaluate(X)
    np.testing.assert_array_equal(ev["cost"], full.cost)


def test_needed_metrics_keep_the_failures_of_bounded_states(tmp_path, repo):
    """Bounds that some individuals exceed between sub-step ends (the interior extremes of i and omega):
    the same failures at the same times with and without the values of max |x_i|."""
    prob = _problem(tmp_path, repo, bounds={"i": 5.0, "omega": 50.0})
    X = _population(prob, n=12, seed=5)
    full, _ = _compare(prob, X)
    failed = full.metrics["failed"]
    assert 0 < failed.sum() < failed.size  # the check is not vacuous


def test_exact_needs_bits():
    assert exact_needs(None) == oe.NEED_ALL
    assert exact_needs({"iae": 1.0, "overshoot": 1.0}) == 0
    assert exact_needs(["ise", "max_abs.i"]) == oe.NEED_ISE | oe.NEED_XABS
    assert exact_needs(["itae"]) == oe.NEED_ITAE


_coef = st.floats(-1e3, 1e3, allow_nan=False, allow_infinity=False)


@settings(max_examples=200, deadline=None)
@given(st.lists(_coef, min_size=oe.DEGREE + 1, max_size=oe.DEGREE + 1), st.floats(1e-6, 1e-2))
@example([0.0, 1.0, -1e3] + [0.0] * (oe.DEGREE - 2), 1e-3)  # y' changes sign at s = 5e-4
def test_scan_is_dpoly_and_no_critical_is_sound(coef, h):
    """``_scan`` gives ``_dpoly``'s values at the scan points to the last bit; where ``_no_critical`` says so,
    y' has one sign at every scan point (so skipping the scan changes nothing)."""
    Y = np.array(coef) * np.array([h ** -min(k, 12) for k in range(oe.DEGREE + 1)]) * 1e-6
    dsc = np.empty(2 * oe.CHECKS)
    oe._scan(Y, h, dsc)
    for i in range(1, oe.CHECKS + 1):
        s = h * i / oe.CHECKS
        assert dsc[oe.CHECKS + i - 1] == s
        assert dsc[i - 1] == oe._dpoly(Y, s)
    if oe._no_critical(Y, h):
        d = np.append(Y[1], dsc[:oe.CHECKS])
        assert (d > 0).all() or (d < 0).all()
