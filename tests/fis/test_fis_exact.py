"""The exact piecewise-linear centroid against a very fine grid.

The fine grid: N = 100001 points over the output range (h = range / 100000), the aggregated set built from
the same rule strengths and integrated with the trapezoid rule. On a piecewise-linear set the trapezoid rule
is exact except in the cells holding a kink (error <= h^2 |slope jump| / 8 each) or a vertical shoulder
(error <= h/2 * jump). With at most 4 terms and slopes <= 100 / range (MF widths >= range / 100 on the
strategy's lattice), the area and moment errors are below 20 h * (height) and the centroid moves by less than
2 h whenever the set's area is at least ~range/100 * height of one term. We assert |exact - fine| <= 2 h
after dropping points whose largest activation is < 1e-3 (where the area can be arbitrarily small).
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from gfstool.fis import compile_fis, evaluate_with_info
from gfstool.fis.evaluate import firing
from gfstool.fis.membership import membership_mixed
from strategies import fis_inputs, fis_params, fis_specs

#: numpy >= 2.0 names it trapezoid (trapz is gone in 2.4); numpy 1.x only has trapz
_trapezoid = getattr(np, "trapezoid", None) or np.trapz

N_FINE = 100_001


def _fine_centroid(c, params, p, x_p) -> tuple[np.ndarray, np.ndarray]:
    """(centroid (B, n_out), largest activation (B, n_out)) for individual p by the trapezoid rule."""
    w = firing(c, params.in_params[p:p + 1], x_p[None])[0]  # (B, R)
    B = x_p.shape[0]
    out = np.empty((B, c.n_out))
    hmax = np.empty((B, c.n_out))
    for o in range(c.n_out):
        s0, s1 = int(c.out_start[o]), int(c.out_start[o + 1])
        K = s1 - s0
        lo, hi = c.out_range[o]
        y = np.linspace(lo, hi, N_FINE)
        mu = membership_mixed(c.out_type[s0:s1], params.out_params[p, None, s0:s1, :], y[:, None])  # (N, K)
        cons = params.cons[p, :, o]
        act = np.stack([np.where(cons == k, w, 0.0).max(axis=-1) for k in range(K)], axis=-1)  # (B, K)
        for b in range(B):
            g = (np.minimum(act[b], mu) if c.imp_op == 0 else act[b] * mu).max(axis=-1)
            area = _trapezoid(g, y)
            out[b, o] = _trapezoid(g * y, y) / area if area > 0 else np.nan
        hmax[:, o] = act.max(axis=-1)
    return out, hmax


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(data=st.data())
def test_exact_centroid_equals_fine_grid(data):
    spec = data.draw(fis_specs(kind="mamdani", defuzzification="centroid", aggregation="max", exact_centroid=True,
                               output_shapes=("tri", "trap"), n_inputs=(1, 2), n_terms=(1, 4)))
    c = compile_fis(spec)
    assert c.exact_ok
    params = data.draw(fis_params(c, P=(1, 3)))
    x = np.stack([data.draw(fis_inputs(spec, n=3)) for _ in range(params.size)])
    y, nf = evaluate_with_info(c, params, x)
    h = (c.out_range[:, 1] - c.out_range[:, 0]) / (N_FINE - 1)
    for p in range(params.size):
        fine, hmax = _fine_centroid(c, params, p, x[p])
        check = ~nf[p] & (hmax >= 1e-3)
        ok = ~check | (np.abs(y[p] - fine) <= 2 * h)
        assert np.all(ok), (p, x[p], y[p], fine, hmax)
        assert np.all(np.where(nf[p], y[p] == c.default, True))


def test_exact_centroid_known_shapes():
    """Closed forms: a fully fired triangle (a, b, c) has centroid (a + b + c) / 3; a right triangle with a
    vertical edge too; a trapezoid clipped at 0.5 under min implication is a trapezoid."""
    from gfstool.spec.fis import FisSpec

    def one(term, imp="min", x=1.0):
        spec = FisSpec.model_validate({
            "exact_centroid": True, "implication": imp,
            "inputs": [{"name": "a", "range": [0, 1], "terms": [{"name": "R", "tri": [0, 1, 1]}]}],
            "outputs": [{"name": "y", "range": [0, 10], "terms": [{"name": "T", **term}]}],
            "rules": ["if a is R then y is T"]})
        return evaluate_with_info(compile_fis(spec), None, np.array([[x]]))[0][0, 0]

    assert abs(one({"tri": [1, 2, 6]}) - 3.0) < 1e-12
    assert abs(one({"tri": [2, 5, 5]}) - 4.0) < 1e-12
    assert abs(one({"tri": [2, 2, 5]}) - 3.0) < 1e-12
    # clipped at 0.5: trapezoid 0..(0.5 at 1..2) on tri(0, 2, 4) -> symmetric, centroid 2
    assert abs(one({"tri": [0, 2, 4]}, x=0.5) - 2.0) < 1e-12
    # prod implication scales the triangle: the centroid does not move
    assert abs(one({"tri": [1, 2, 6]}, imp="prod", x=0.3) - 3.0) < 1e-12
    # trap (0, 1, 3, 10) fully fired: area 1/2 + 2 + 7/2 = 6, moment 1/3 + 4 + (7/2)(3 + 7/3) = 23
    assert abs(one({"trap": [0, 1, 3, 10]}) - 23 / 6) < 1e-12


def tiny_activation_spec(implication: str):
    """One rule fired at mu = x on a rising edge, so x = 1e-316 fires it at a subnormal degree."""
    from gfstool.spec.fis import FisSpec

    return FisSpec.model_validate({
        "name": "tiny", "exact_centroid": True, "implication": implication,
        "inputs": [{"name": "a", "range": [0, 1], "terms": [{"name": "R", "tri": [0, 1, 1]}]}],
        "outputs": [{"name": "y", "range": [0, 0.3], "terms": [{"name": "T", "trap": [0, 0, 0, 0.003]}]}],
        "rules": ["if a is R then y is T"]})


#: (implication, centroid as the activation h -> 0+): min clips the trapezoid to the rectangle [0, 0.003];
#: prod scales it, and a trapezoid (0, 0, 0, 0.003) is the right triangle with centroid 0.003 / 3
TINY_CASES = [("min", 0.0015), ("prod", 0.001)]


@pytest.mark.parametrize("implication, limit", TINY_CASES)
@pytest.mark.parametrize("x", [1e-316, 4.4922257e-317, 5e-324, 1e-200])
def test_exact_centroid_of_tiny_activations(implication, limit, x):
    """Found by the random-FIS test: at a subnormal activation (a gauss term 38 sigma away) the kernel gave
    0.0015031 and numpy 0.00146644 for 0.0015, since a product of subnormals keeps only a few bits. Both now
    scale such activations by a power of two (changing no bit of a normal-range centroid). Exact up to
    O(h) terms and the rounding of ~10 pieces' sums: 32 ulps of the limit."""
    from gfstool.fis.fast import evaluate_fast

    c = compile_fis(tiny_activation_spec(implication))
    pts = np.array([[x]])
    y_np = evaluate_with_info(c, None, pts)[0][0, 0]
    y_kernel = evaluate_fast(c, None, pts[None])[0, 0, 0]
    assert abs(y_np - limit) <= 32 * 2.0 ** -53 * limit, y_np
    assert abs(y_kernel - limit) <= 32 * 2.0 ** -53 * limit, y_kernel
