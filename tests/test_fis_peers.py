"""gfstool's evaluator against scikit-fuzzy and pyfuzzylite on random FISs and random inputs.

Engines are built programmatically from the same FisSpec (``tests/fis_peers.py`` lists the conventions).
Let h = (hi - lo) / 2000 be the output grid step: gfstool runs at ``resolution = 2001`` (spacing h),
scikit-fuzzy on 2001-point universes, pyfuzzylite with ``resolution = 2000`` midpoints (spacing h).

Tolerances, from the sampling each side does (measured maxima over ~1000 random cases in brackets):
- centroid, gfstool grid: our sum over grid points weights the two end points fully (MATLAB's
  ``sum(y mu) / sum(mu)``), a Riemann sum whose error is <= h/2 at an end where the set is > 0, plus O(h) per
  vertical shoulder that falls between samples; the peers' errors are of the same order.  tol = h  [0.6 h]
- centroid, gfstool exact (tri/trap outputs, max aggregation): ours has no sampling error. scikit-fuzzy also
  integrates its piecewise-linear set exactly but interpolates across crossings of two terms inside one
  grid cell (O(h^2)) and smears a vertical shoulder over one cell (a triangle of area <= h/2 * height next
  to the set, so the centroid moves by < h/2): tol = h / 2 [0.33 h]; 0.01 h on the shipped FISs, which have no
  vertical edge on the output. pyfuzzylite's midpoint sums are O(h) only at shoulders: tol = h / 2 [0.006 h]
- bisector: ours is the first grid point where the running sum reaches half, pyfuzzylite the mean of the
  midpoints closest to half, scikit-fuzzy the exact bisector of its set: each within one step of the true
  bisector, so tol = 2 h vs pyfuzzylite [1.5 h], 1.5 h vs scikit-fuzzy [0.98 h].
- mom/som/lom (scikit-fuzzy only): the ends of a plateau are found to within one step: tol = 1.5 h [1.0 h].
  pyfuzzylite finds the maximum by exact equality on midpoints, so two peaks of slightly different sampled
  height (e.g. prod implication, two triangles) give it one peak and us both: not comparable.
- Sugeno wtaver/wtsum vs pyfuzzylite: the same arithmetic, 1e-9 relative.
A set that is nonzero on at most 2 of our grid points (measure ~0 inside the range) may miss every
pyfuzzylite midpoint, which then reports its default: accepted (checked on the reference's sampled set).
Points where gfstool reports no rule firing are compared only as "ours is the default" (scikit-fuzzy raises or
returns 0 there). scikit-fuzzy also loses its cut points when the firing strength is below ~1e-6 (its
``_interp_universe_fast`` on a set of height 1e-14 returns the wrong abscissae), so such points are skipped.
"""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from fis_peers import fuzzylite_eval, skfuzzy_eval, to_fuzzylite, to_skfuzzy
from gfstool.fis import compile_fis, evaluate_with_info
from gfstool.fis.evaluate import firing
from gfstool.fis.reference import aggregated_sets
from strategies import fis_inputs, fis_specs

pytest.importorskip("fuzzylite")
pytest.importorskip("skfuzzy")

SETTINGS = settings(max_examples=60, deadline=None,
                    suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much])


def _steps(spec) -> np.ndarray:
    return np.array([(o.range[1] - o.range[0]) / 2000 for o in spec.outputs])


def _ours(spec, x):
    c = compile_fis(spec)
    y, nf = evaluate_with_info(c, None, x)
    return c, y, nf


def _strength(c, x) -> np.ndarray:
    """Largest rule strength per point and output (B, n_out)."""
    w = firing(c, c.in_params[None], x[None])[0]  # (B, R)
    return np.stack([np.where(c.cons[:, o] >= 0, w, 0.0).max(axis=-1) for o in range(c.n_out)], axis=-1)


@SETTINGS
@given(data=st.data())
def test_mamdani_centroid_and_bisector_match_pyfuzzylite(data):
    spec = data.draw(fis_specs(kind="mamdani", defuzzification=("centroid", "bisector"), n_inputs=(1, 3),
                               n_terms=(1, 3), resolution=2001))
    x = data.draw(fis_inputs(spec, n=(1, 5)))
    c, y, nf = _ours(spec, x)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        theirs = fuzzylite_eval(to_fuzzylite(spec, 2000), spec, x)
    h = _steps(spec)
    default = np.array([o.default_value for o in spec.outputs])
    assert np.all(np.where(nf, y == default, True))
    if spec.defuzzification == "bisector":
        tol = 2 * h
    else:
        tol = 0.5 * h if (spec.exact_centroid and c.exact_ok) else h
    ok = nf | (np.abs(y - theirs) <= tol)
    # A set of measure ~0 in the range (e.g. tri(-0.003, 0, 0) on [0, 0.3]: only y = lo) is a point mass on
    # our grid but misses every pyfuzzylite midpoint, which then reports its default: accept exactly that.
    for b, o in zip(*np.nonzero(~ok)):
        if theirs[b, o] == default[o]:
            _, g = aggregated_sets(spec, x[b])[o]
            ok[b, o] = np.count_nonzero(np.array(g) > 0) <= 2
    assert np.all(ok), (x, y, theirs, nf, tol)


@SETTINGS
@given(data=st.data())
def test_sugeno_matches_pyfuzzylite(data):
    spec = data.draw(fis_specs(kind="sugeno", n_inputs=(1, 3), n_terms=(1, 3)))
    x = data.draw(fis_inputs(spec, n=(1, 5)))
    c, y, nf = _ours(spec, x)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        theirs = fuzzylite_eval(to_fuzzylite(spec), spec, x)
    scale = np.maximum(1.0, np.abs(theirs))
    ok = np.where(nf, y == np.array([o.default_value for o in spec.outputs]), np.abs(y - theirs) <= 1e-9 * scale)
    assert np.all(ok), (x, y, theirs, nf)


def _check_skfuzzy(data):
    spec = data.draw(fis_specs(kind="mamdani", implication="min", aggregation="max",
                               defuzzification=("centroid", "bisector", "mom", "som", "lom"),
                               n_inputs=(1, 2), n_terms=(1, 3), output_shapes=("tri", "trap"), resolution=2001))
    x = data.draw(fis_inputs(spec, n=(1, 3), outside=False))
    c, y, nf = _ours(spec, x)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        theirs = skfuzzy_eval(to_skfuzzy(spec, 2001), spec, x)
    h = _steps(spec)
    d = spec.defuzzification
    if d == "centroid":
        tol = 0.5 * h if spec.exact_centroid else h
    else:
        tol = 1.5 * h
    compare = ~nf & (_strength(c, x) >= 1e-6) & np.isfinite(theirs)
    ok = ~compare | (np.abs(y - theirs) <= tol)
    assert np.all(ok), (x, y, theirs, nf, tol)


@settings(max_examples=8, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(data=st.data())
def test_mamdani_matches_scikit_fuzzy(data):
    """A few examples in the default run (building a scikit-fuzzy system costs ~1 s); more in the slow set."""
    _check_skfuzzy(data)


@pytest.mark.slow
@settings(max_examples=200, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(data=st.data())
def test_mamdani_matches_scikit_fuzzy_many(data):
    _check_skfuzzy(data)


def test_thesis_fiss_match_both_peers():
    """The two shipped FISs on a 200-point sweep: exact centroid vs pyfuzzylite and scikit-fuzzy."""
    from pathlib import Path

    from gfstool.spec.base import validate
    from gfstool.spec.fis import FisSpec
    from gfstool.spec.yamlload import load_yaml

    root = Path(__file__).resolve().parents[1]
    for name in ("fan.yaml", "cart_fis.yaml"):
        data, lines = load_yaml(root / "specs" / name)
        spec = validate(FisSpec, data["fis"], lines, ("fis",)).model_copy(update={"exact_centroid": True})
        rng = np.random.default_rng(7)
        # the part of each range the MFs cover (the cart's x2 universe runs past VeryClose's foot)
        lo = np.array([max(v.range[0], min(t.params[0] for t in v.terms)) for v in spec.inputs])
        hi = np.array([min(v.range[1], max(t.params[-1] for t in v.terms)) for v in spec.inputs])
        x = lo + (hi - lo) * rng.random((200, len(lo)))
        _, y, nf = _ours(spec, x)
        assert not nf.any()
        h = _steps(spec)
        fl = fuzzylite_eval(to_fuzzylite(spec, 2000), spec, x)
        np.testing.assert_allclose(y, fl, rtol=0, atol=0.5 * h.max())
        # input grid step 0.1 on x2 (cart corners 49.8, 50.1, 99.9, 100, 100.1 on it), 0.012 on v2
        sk = skfuzzy_eval(to_skfuzzy(spec, 2001, 1011), spec, x[:40])
        np.testing.assert_allclose(y[:40], sk, rtol=0, atol=0.01 * h.max())
