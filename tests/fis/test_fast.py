"""The numba kernel (gfstool.fis.fast) equals the numpy evaluator (gfstool.fis.evaluate).

Tolerance 1e-9 * scale (scale = max(1, |output range|, |y|)): both compute the same formulas, in a different
order of floating-point operations. Bisector, mom, som and lom pick grid points by comparisons; there a
rounding difference can flip a near-tie, so a mismatch of exactly one grid step is accepted when, and only
when, the numpy aggregated set itself has a near-tie there (checked with the grid values, see ``_near_tie``).
A Tsukamoto output adds the slack of its terms' inverses over an activation rounding error
(``test_fis_reference._tsukamoto_slack``): an S-shape's inverse turns one ulp at its top into 7e-9 of its width.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from gfstool.fis import compile_fis, evaluate
from gfstool.fis.fast import evaluate_fast, fast_params, fast_structure, fis_eval
from gfstool.spec.base import validate
from gfstool.spec.fis import FisSpec
from gfstool.spec.yamlload import load_yaml
from strategies import fis_inputs, fis_params, fis_specs

SETTINGS = settings(max_examples=200, deadline=None, suppress_health_check=[HealthCheck.too_slow])
REPO = Path(__file__).resolve().parents[2]


def _cart():
    data, lines = load_yaml(REPO / "specs" / "cart_fis.yaml")
    return compile_fis(validate(FisSpec, data["fis"], lines, ("fis",)))


def _compare(spec, c, params, x, y_fast):
    y_ref = evaluate(c, params, x)
    assert y_fast.shape == y_ref.shape
    assert np.all(np.isfinite(y_fast))
    lo, hi = c.out_range[:, 0], c.out_range[:, 1]
    scale = np.maximum.reduce([np.ones_like(lo), np.abs(lo), np.abs(hi)])
    scale = np.maximum(scale, np.abs(y_ref))
    tol = 1e-9 * scale
    if params is None and spec.type in ("tsukamoto", "hybrid"):  # the inverse's conditioning, per point
        from test_fis_reference import _tsukamoto_slack

        tol = tol + np.array([[_tsukamoto_slack(spec, xb) for xb in xp] for xp in np.asarray(x)])
    bad = np.abs(y_fast - y_ref) > tol
    if not bad.any():
        return
    pickers = spec.type == "mamdani" and spec.defuzzification in ("bisector", "mom", "som", "lom") \
        and not (spec.exact_centroid and c.exact_ok)
    assert pickers, (np.argwhere(bad)[:5], y_fast[bad][:5], y_ref[bad][:5])
    step = (hi - lo) / (c.resolution - 1)
    d = np.abs(y_fast - y_ref) / step
    # a flipped near-tie moves the pick by one grid step (mom: half a step per flipped end)
    assert np.all(d[bad] <= 1.0 + 1e-6), (d[bad], spec.defuzzification)
    # and it is rare: the numpy result under a 1e-12 relative input perturbation flips as well
    x2 = x * (1 + 1e-12) + 1e-12
    y2 = evaluate(c, params, x2)
    y2f = evaluate_fast(c, params, x2)
    assert np.all(np.abs(y2f - y2)[bad] <= 1.0 * step.max() + 1e-9), "mismatch is not a near-tie"


@SETTINGS
@given(data=st.data())
def test_fast_equals_numpy_on_random_fis(data):
    spec = data.draw(fis_specs())
    c = compile_fis(spec)
    params = data.draw(fis_params(c, P=(1, 3)))
    B = data.draw(st.integers(1, 5))
    x = np.stack([data.draw(fis_inputs(spec, n=B)) for _ in range(params.size)])
    y = evaluate_fast(c, params, x)
    _compare(spec, c, params, x, y)


@SETTINGS
@given(data=st.data())
def test_fast_equals_numpy_exact_centroid(data):
    """The exact piecewise-linear centroid (tri/trap outputs, max aggregation), both implications."""
    spec = data.draw(fis_specs(kind="mamdani", output_shapes=("tri", "trap"), aggregation="max",
                               defuzzification="centroid", exact_centroid=True))
    c = compile_fis(spec)
    assert c.exact_ok
    params = data.draw(fis_params(c, P=(1, 3)))
    x = data.draw(fis_inputs(spec, n=(1, 8)))[None]
    y = evaluate_fast(c, params, np.broadcast_to(x, (params.size,) + x.shape[1:]))
    _compare(spec, c, params, np.broadcast_to(x, (params.size,) + x.shape[1:]), y)


def test_cart_fis_dense_grid_equals_numpy():
    c = _cart()
    x2 = np.concatenate([np.linspace(-1, 101, 409), [49.8, 50.1, 99.9, 100, 100.1]])
    v2 = np.concatenate([np.linspace(-7, 7, 57), [-0.2792, 0, 0.2792, 1e-300, -1e-12]])
    x = np.stack(np.meshgrid(x2, v2), -1).reshape(1, -1, 2)
    y = evaluate_fast(c, None, x)
    np.testing.assert_allclose(y, evaluate(c, None, x), rtol=0, atol=1e-12)
    # the hand-tuned controller: full force far away, zero at rest by the wall
    assert evaluate_fast(c, None, np.array([[0.0, 0.0]]))[0, 0] == pytest.approx(1.0, abs=1e-12)
    assert abs(evaluate_fast(c, None, np.array([[99.95, 0.0]]))[0, 0]) < 1e-12


def test_shapes_and_broadcasting():
    c = _cart()
    p = c.params(4)
    p.in_params[1, 0, 2:] = [40.0, 45.0]  # individual 1: Far ends and Close starts earlier
    p.in_params[1, 1, :2] = [40.0, 45.0]
    x = np.array([[[45.0, 1.0]]])
    y = evaluate_fast(c, p, x)  # (1, B, n_in) broadcast to P = 4
    assert y.shape == (4, 1, 1)
    np.testing.assert_allclose(y, evaluate(c, p, np.broadcast_to(x, (4, 1, 2))), atol=1e-12)
    assert y[1, 0, 0] < y[0, 0, 0]  # it brakes already
    assert evaluate_fast(c, None, np.zeros((3, 2))).shape == (3, 1)
    assert evaluate_fast(c, c.params(2), np.zeros((2, 0, 2))).shape == (2, 0, 1)
    with pytest.raises(ValueError, match="must be"):
        evaluate_fast(c, None, np.zeros((1, 3, 5)))


def test_scalar_kernel_reports_no_fire():
    """fis_eval returns how many outputs fell back to their default."""
    spec = FisSpec.model_validate({
        "inputs": [{"name": "x", "range": [0, 1], "terms": [{"name": "A", "tri": [0, 0, 0.5]}]}],
        "outputs": [{"name": "y", "range": [0, 1], "default": 0.25,
                     "terms": [{"name": "B", "tri": [0, 0.5, 1]}]}],
        "rules": {"grid": ["B"]},
    })
    c = compile_fis(spec)
    s = fast_structure(c)
    ip, op, cons = fast_params(c.params(1))
    y = np.empty(1)
    work = np.empty(s.ints[12])
    assert fis_eval(s, ip[0], op[0], cons[0], np.array([0.9]), y, work) == 1
    assert y[0] == 0.25
    assert fis_eval(s, ip[0], op[0], cons[0], np.array([0.1]), y, work) == 0
    assert y[0] == pytest.approx(0.5)


@SETTINGS
@given(data=st.data())
def test_classic_path_bit_identical_to_general_kernel(data):
    """fis_eval's own path for a classic Sugeno / Mamdani-wtaver FIS (issue 11) gives exactly the numbers and
    no-fire count of ``_eval_general`` (the kernels every other FIS takes): the same operations in the same
    order, so equality is exact."""
    from gfstool.fis.fast import EXTRA, WORK, _eval_general

    kind = data.draw(st.sampled_from(["sugeno", "mamdani"]))
    spec = data.draw(fis_specs(kind=kind, **({} if kind == "sugeno" else {"defuzzification": "wtaver"})))
    c = compile_fis(spec)
    s = fast_structure(c)
    if c.beyond_classic() is not None:
        assert s.ints[EXTRA] == 1
        return
    assert s.ints[EXTRA] == 0
    ip, op, cons = fast_params(data.draw(fis_params(c, P=1)))
    x = data.draw(fis_inputs(spec, n=(1, 6)))
    y1, y2 = np.empty(c.n_out), np.empty(c.n_out)
    work = np.full(s.ints[WORK], np.nan)
    for xb in np.ascontiguousarray(x):
        n1 = fis_eval(s, ip[0], op[0], cons[0], xb, y1, work)
        n2 = _eval_general(s, ip[0], op[0], cons[0], xb, y2, work)
        assert n1 == n2
        assert np.array_equal(y1, y2, equal_nan=True), (xb, y1, y2)
