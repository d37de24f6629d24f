"""The vectorized evaluator equals the scalar reference, for every operator combination.

Tolerance: both compute the same formulas on the same output grid; they differ only in the order of
floating-point operations (numpy reductions vs Python loops, ``1 - prod(1 - m)`` vs the iterated
``a + b - ab``), i.e. by a few ulps of the values involved. Centroid, wtaver and wtsum are continuous in those
values, so ``|y - y_ref| <= 1e-9 * scale`` (scale = max(1, |range| of the output, |y|); sugeno linear
consequents can exceed the range). Bisector, mom, som and lom pick grid points by comparisons; an ulp can
flip a tie, so on a mismatch we accept the vectorized value only if the reference gives exactly that value
when its tie-breaking threshold moves by 1e-9 relative (``defuzz_grid(half=...)`` / ``at_max=...``).
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from gfstool.fis import compile_fis, evaluate, evaluate_with_info
from gfstool.fis.reference import aggregated_sets, defuzz_grid, evaluate_scalar
from strategies import fis_inputs, fis_params, fis_specs, spec_with_params

SETTINGS = settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])


def _scale(spec, y):
    lo = np.array([o.range[0] for o in spec.outputs])
    hi = np.array([o.range[1] for o in spec.outputs])
    y = np.abs(np.asarray(y)).reshape(-1, len(lo)).max(axis=0)
    return np.maximum.reduce([np.ones_like(lo), np.abs(lo), np.abs(hi), y])


def _tie_values(spec, x, o) -> list[float]:
    """The values the reference's grid defuzzifier gives output ``o`` when its tie-breaking thresholds move
    by 1e-9 relative (bisector: half of the area; mom/som/lom: the at-maximum band)."""
    ys, g = aggregated_sets(spec, x)[o]
    d = spec.defuzzification
    if d == "bisector":
        return [defuzz_grid(d, ys, g, half=0.5 * (1 + e)) for e in (-1e-9, 1e-9)]
    return [defuzz_grid(d, ys, g, at_max=m) for m in (0.0, 1e-9)]


EPS = np.finfo(float).eps


def _tsukamoto_slack(spec, x) -> np.ndarray:
    """(n_out,) extra tolerance of Tsukamoto outputs, from the inverse's conditioning. The two evaluators'
    activations differ by rounding only: each of a rule's at most ``n_in`` t-norm steps and each of a term's
    s-norm folds (the kernel folds probor in log space, the reference as ``a + b - ab``) is within 2 ulp of 1,
    so ``|da| <= 4 eps (n_in + n_rules)``. A term's inverse can amplify that without bound where its slope is
    0: an S-shape near its top is ``z = b - (b - a) sqrt((1 - a) / 2)``, so ``da = eps`` moves z by ``(b - a)
    * 7e-9``. The slack of a term is how far the reference's own inverse moves over ``a +- da`` (clipped to the
    output range, as both evaluators clip), weighted as the output weights the term."""
    from gfstool.fis.reference import _fire, _grouped
    from gfstool.fis.registry import BY_NAME

    out = np.zeros(len(spec.outputs))
    if spec.type not in ("tsukamoto", "hybrid"):
        return out
    _, fired = _fire(spec, x)
    da = 4 * EPS * (len(spec.inputs) + len(fired))
    for j, o in enumerate(spec.outputs):
        if spec.output_kind(o) != "tsukamoto":
            continue
        acts = _grouped(o, [(w[o.name], c[o.name]) for w, c in fired if o.name in c], spec.output_aggregation(o))
        den = sum(acts)
        for a, t in zip(acts, o.terms):
            if a > 0 and den > 0:
                inv = BY_NAME[t.type].tsukamoto[2]
                zs = [min(max(inv(list(t.params), min(max(v, 1e-300), 1.0)), o.range[0]), o.range[1])
                      for v in (a - da, min(a, 1.0), a + da)]
                out[j] += a / den * (max(zs) - min(zs)) + (o.range[1] - o.range[0]) * da / den
    return out


def _check(spec, y, x):
    """y (B, n_out) from the vectorized path vs the reference on each row of x."""
    for b in range(x.shape[0]):
        ref = np.array(evaluate_scalar(spec, x[b]))
        assert np.all(np.isfinite(y[b])), (x[b], y[b])
        tol = 1e-9 * _scale(spec, ref) + _tsukamoto_slack(spec, x[b])
        bad = np.abs(y[b] - ref) > tol
        if np.any(bad) and spec.type == "mamdani" and spec.defuzzification in ("bisector", "mom", "som", "lom"):
            for o in np.flatnonzero(bad):
                alts = [v for v in _tie_values(spec, x[b], o) if v is not None]
                assert any(abs(y[b][o] - v) <= tol[o] for v in alts), (x[b], o, y[b], ref, alts)
            continue
        np.testing.assert_allclose(y[b], ref, rtol=0, atol=tol.max(), err_msg=str(x[b]))


@SETTINGS
@given(data=st.data())
def test_vectorized_equals_reference_spec_params(data):
    spec = data.draw(fis_specs(exact_centroid=False))
    x = data.draw(fis_inputs(spec, n=(1, 6)))
    c = compile_fis(spec)
    y = evaluate(c, None, x)
    assert y.shape == (x.shape[0], len(spec.outputs))
    _check(spec, y, x)


@SETTINGS
@given(data=st.data())
def test_vectorized_equals_reference_per_individual(data):
    """P > 1: every individual has its own MF parameters, its own consequents, its own inputs."""
    spec = data.draw(fis_specs(exact_centroid=False, n_inputs=(1, 2), n_terms=(1, 3)))
    c = compile_fis(spec)
    params = data.draw(fis_params(c, P=(2, 4)))
    P = params.size
    xs = [data.draw(fis_inputs(spec, n=3)) for _ in range(P)]
    x = np.stack(xs)  # (P, 3, n_in)
    y, nf = evaluate_with_info(c, params, x)
    assert y.shape == (P, 3, len(spec.outputs)) and nf.shape == y.shape
    for p in range(P):
        sp = spec_with_params(spec, params, p)
        _check(sp, y[p], x[p])
        # the per-individual result equals evaluating that individual alone
        alone = evaluate(compile_fis(sp), None, x[p])
        np.testing.assert_allclose(y[p], alone, rtol=0, atol=1e-12 * _scale(sp, alone).max())


@pytest.mark.parametrize("kind", ["mamdani", "sugeno"])
@pytest.mark.parametrize("rules", ["grid", "explicit"])
@settings(max_examples=40, deadline=None)
@given(data=st.data())
def test_every_operator_combination(kind, rules, data):
    """Sweep and/or/implication/aggregation/defuzzifier per (type, rule form) explicitly, so that each
    combination is exercised regardless of how the general test's draws fall."""
    from itertools import product

    combos = list(product(["min", "prod"], ["max", "probor"], ["min", "prod"], ["max", "sum", "probor"],
                          ["centroid", "bisector", "mom", "som", "lom", "wtaver"] if kind == "mamdani"
                          else ["wtaver", "wtsum"]))
    a, o, i, g, d = data.draw(st.sampled_from(combos))
    spec = data.draw(fis_specs(kind=kind, rules=rules, and_=a, or_=o, implication=i, aggregation=g,
                               defuzzification=d, exact_centroid=False, n_inputs=(1, 2), n_terms=(1, 3)))
    x = data.draw(fis_inputs(spec, n=3))
    _check(spec, evaluate(compile_fis(spec), None, x), x)


def test_combination_sweep_is_complete():
    """Deterministic companion of the hypothesis sweep: one fixed FIS, every combination, many inputs."""
    from itertools import product

    from gfstool.spec.fis import FisSpec

    base = {
        "inputs": [
            {"name": "a", "range": [0, 1], "terms": [{"name": "L", "trap": [0, 0, 0.3, 0.6]},
                                                      {"name": "M", "gauss": [0.15, 0.5]},
                                                      {"name": "H", "tri": [0.4, 1, 1]}]},
            {"name": "b", "range": [-1, 1], "terms": [{"name": "N", "sigmoid": [-6, 0]},
                                                       {"name": "P", "gbell": [0.5, 2, 1]}]},
        ],
        "rules": ["if a is L and b is N then y is T0",
                  "if a is not M or b is P then y is T1 with 0.6",
                  "if a is H then y is T2",
                  {"if": {"a": "any", "b": "not P"}, "then": {"y": "T1"}, "weight": 0.3}],
    }
    mam_out = [{"name": "y", "range": [0, 10], "terms": [{"name": "T0", "tri": [0, 0, 4]},
                                                          {"name": "T1", "trap": [2, 4, 6, 8]},
                                                          {"name": "T2", "gauss": [1.5, 9]}]}]
    sug_out = [{"name": "y", "range": [0, 10], "terms": [{"name": "T0", "constant": [1]},
                                                          {"name": "T1", "linear": [2, -1, 3]},
                                                          {"name": "T2", "constant": [9]}]}]
    rng = np.random.default_rng(1)
    x = np.column_stack([rng.uniform(-0.2, 1.2, 40), rng.uniform(-1.2, 1.2, 40)])
    n = 0
    for kind, outs, defs in (("mamdani", mam_out, ["centroid", "bisector", "mom", "som", "lom", "wtaver"]),
                             ("sugeno", sug_out, ["wtaver", "wtsum"])):
        for a, o, i, g, d in product(["min", "prod"], ["max", "probor"], ["min", "prod"], ["max", "sum", "probor"], defs):
            spec = FisSpec.model_validate({**base, "type": kind, "outputs": outs, "and": a, "or": o,
                                           "implication": i, "aggregation": g, "defuzzification": d,
                                           "resolution": 101})
            _check(spec, evaluate(compile_fis(spec), None, x), x)
            n += 1
    assert n == 2 * 2 * 2 * 3 * 8
