"""gfstool's evaluator against scikit-fuzzy and pyfuzzylite on random FISs and random inputs.

Engines are built programmatically from the same FisSpec (``tests/fis_peers.py`` lists the conventions).
Let h = (hi - lo) / 2000 be the output grid step: gfstool runs at ``resolution = 2001`` (spacing h),
scikit-fuzzy on 2001-point universes, pyfuzzylite with ``resolution = 2000`` midpoints (spacing h).

No fixed multiple of h bounds the difference for every set the strategies draw: a term that is one node of
height 1 at the range's end (``tri(-0.003, 0, 0)`` on ``[0, 0.3]``) counts as h of area in our sum, h / 2 in
scikit-fuzzy's interpolant and nothing at pyfuzzylite's midpoints (1.2 h apart with pyfuzzylite, 250 h with
scikit-fuzzy beside a weak term elsewhere), and two lumps of equal area with a gap between make every point
of the gap a bisector. So each comparison is bounded per point from the two rules applied to the same set
(derivations in ``tests/fis_peers.py``: an exact identity between the node sum and the peer's rule, with the
difference of the two rules on each cell bounded by the set's oscillation there, which follows from the MF
shapes), plus float rounding:
- pyfuzzylite (centroid, bisector): first, pyfuzzylite equals its own rule applied to gfstool's aggregated
  set at its midpoints, to rounding: the inference agrees exactly and only the quadrature differs. Then our
  grid value is within ``centroid_gap_bound`` / ``bisector_gap_bound`` (``midpoint_error_bound`` for our
  exact centroid) of pyfuzzylite's. Where the set misses every midpoint, pyfuzzylite reports its default.
  Measured over 150 random draws: pyfuzzylite vs its rule on our set 4e-16 of the range (slack 1e-9); our
  difference from pyfuzzylite at most 0.68 of the centroid bound and 0.23 of the bisector bound.
- scikit-fuzzy (centroid, bisector): it integrates a piecewise-linear set through our nodes (plus cut points
  inside cells) exactly: ``centroid_gap_bound(rule="linear")``, ``bisector_gap_bound(shift=1)``,
  ``midpoint_error_bound`` for our exact centroid. mom/som/lom: the ends of a plateau are found to within one
  step of either grid: 1.5 h (min implication and tri/trap outputs only, so plateaus sit at cut levels).
  pyfuzzylite finds the maximum by exact equality on midpoints, so two peaks of slightly different sampled
  height (e.g. prod implication, two triangles) give it one peak and us both: not compared.
- Sugeno wtaver/wtsum vs pyfuzzylite: the same arithmetic, 1e-9 relative.
Points where gfstool reports no rule firing are compared only as "ours is the default" (scikit-fuzzy raises or
returns 0 there). scikit-fuzzy also loses its cut points when the firing strength is below ~1e-6 (its
``_interp_universe_fast`` on a set of height 1e-14 returns the wrong abscissae), so such points are skipped.

The pyfuzzylite tests are marked ``peers`` and run in their own environment (pyfuzzylite 8.0.6 requires
numpy < 2; README "Tests"): ``pytest -m peers``. Selected without pyfuzzylite installed they fail.
"""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st

from fis_peers import (ROUNDING, aggregated_set, bisector_gap_bound, cell_envelope, centroid_gap_bound,
                       fuzzylite_eval, fuzzylite_rule_on_our_set, midpoint_error_bound, skfuzzy_eval, to_fuzzylite,
                       to_skfuzzy)
from gfstool.fis import compile_fis, evaluate_with_info
from gfstool.fis.evaluate import firing
from gfstool.spec.fis import FisSpec
from strategies import fis_inputs, fis_specs

#: pyfuzzylite's integral defuzzifiers' resolution here (midpoints); gfstool runs at N_FL + 1 nodes
N_FL = 2000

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


@st.composite
def _mamdani_cases(draw):
    spec = draw(fis_specs(kind="mamdani", defuzzification=("centroid", "bisector"), n_inputs=(1, 3),
                          n_terms=(1, 3), resolution=N_FL + 1))
    return spec, draw(fis_inputs(spec, n=(1, 5)))


def _fis(outputs, rules, defuzzification="centroid", inputs=None):
    inputs = inputs or [{"name": "x0", "range": [0, 0.3], "terms": [{"name": "T0", "tri": [0, 0, 0.003]},
                                                                    {"name": "T1", "gauss": [0.009, 0]}]},
                        {"name": "x1", "range": [0, 0.3], "terms": [{"name": "T0", "gauss": [0.045, 0.15]}]}]
    return FisSpec.model_validate({"name": "random", "defuzzification": defuzzification, "resolution": N_FL + 1,
                                   "inputs": inputs, "outputs": outputs, "rules": rules})


#: found by hypothesis (seed 3; issue 16 item 1 reports its sibling): terms 20 grid steps wide at the lower end
#: of the range, one of them (tri(-0.003, 0, 0)) a single node of height 1 that no midpoint sees; our full end
#: weight moves the centroid by 1.22 h, past the old fixed tolerance of h
NARROW_AT_LO = (_fis(
    [{"name": "y0", "range": [0, 0.3], "terms": [{"name": "T0", "tri": [0, 0, 0.003]}, {"name": "T1", "tri": [0, 0, 0.003]}]},
     {"name": "y1", "range": [0, 0.3], "terms": [{"name": "T0", "tri": [0, 0, 0.003]}, {"name": "T1", "tri": [-0.003, 0, 0]}]}],
    ["if x1 is not T0 then y0 is T0 and y1 is T0", "if x0 is T0 then y0 is T0", "if x1 is T0 then y0 is T0 and y1 is T1"]),
    np.array([[0.0, 0.183], [0.0, 0.0]]))

#: two lumps of equal area with a gap between: every point of the gap is a bisector; ours takes the first node
#: where the running sum reaches half (the first lump's end), pyfuzzylite the mean of the gap's midpoints
GAP = (_fis([{"name": "y", "range": [0, 1], "terms": [{"name": "A", "tri": [0.1, 0.2, 0.3]}, {"name": "B", "tri": [0.7, 0.8, 0.9]}]}],
            ["if x0 is T1 then y is A", "if x0 is T1 then y is B"], "bisector"),
       np.array([[0.0, 0.1], [0.004, 0.2]]))


@pytest.mark.peers
@SETTINGS
@example(case=NARROW_AT_LO)
@example(case=GAP)
@given(case=_mamdani_cases())
def test_mamdani_centroid_and_bisector_match_pyfuzzylite(case):
    _check_against_pyfuzzylite(*case)


def _check_against_pyfuzzylite(spec, x):
    """(1) pyfuzzylite equals its own rule on gfstool's aggregated set, to float rounding (the inference
    agrees exactly); (2) gfstool's grid value is within the bound the two rules allow (module notes)."""
    c, y, nf = _ours(spec, x)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        theirs = fuzzylite_eval(to_fuzzylite(spec, N_FL), spec, x)
    default = np.array([o.default_value for o in spec.outputs])
    assert np.all(np.where(nf, y == default, True))
    bisector = spec.defuzzification == "bisector"
    exact = spec.exact_centroid and c.exact_ok and not bisector
    for o, v in enumerate(spec.outputs):
        lo, hi = v.range
        slack = ROUNDING * max(abs(lo), abs(hi), hi - lo)
        want_lo, want_hi = fuzzylite_rule_on_our_set(c, x, o, N_FL, bisector)
        missed = np.isnan(want_lo)  # no midpoint inside the set: pyfuzzylite reports its default
        assert np.all(np.where(missed, theirs[:, o] == default[o], True)), (o, theirs[:, o])
        assert np.all(missed | ((want_lo - slack <= theirs[:, o]) & (theirs[:, o] <= want_hi + slack))), \
            (o, x, theirs[:, o], want_lo, want_hi)
        nodes = np.linspace(lo, hi, spec.resolution)
        a = aggregated_set(c, x, o, nodes)
        g_lo, g_hi = cell_envelope(c, x, o, nodes)
        if bisector:
            bound = bisector_gap_bound(a, g_lo, g_hi, lo, hi)
        elif exact:  # ours integrates the set exactly: the midpoint rule's own error, same identity with a = g
            bound = midpoint_error_bound(g_lo, g_hi, lo, hi, theirs[:, o])
        else:
            bound = centroid_gap_bound(a, g_lo, g_hi, lo, hi, theirs[:, o])
        compare = ~nf[:, o] & ~missed
        assert np.all(~compare | (np.abs(y[:, o] - theirs[:, o]) <= bound)), (o, x, y[:, o], theirs[:, o], bound)


@pytest.mark.peers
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


@st.composite
def _skfuzzy_cases(draw):
    spec = draw(fis_specs(kind="mamdani", implication="min", aggregation="max",
                          defuzzification=("centroid", "bisector", "mom", "som", "lom"),
                          n_inputs=(1, 2), n_terms=(1, 3), output_shapes=("tri", "trap"), resolution=2001))
    return spec, draw(fis_inputs(spec, n=(1, 3), outside=False))


#: a set that is one node of height ~1 at the range's end (tri(-20, 0, 0)) beside a weak term far away: our
#: full end weight counts that node as h of area, scikit-fuzzy's interpolant as h / 2: 250 h apart
POINT_MASS_AT_LO = (FisSpec.model_validate({
    "name": "random", "resolution": 2001,
    "inputs": [{"name": "x0", "range": [0, 1], "terms": [{"name": "A", "tri": [0, 0, 1]}, {"name": "B", "tri": [0, 1, 1]}]}],
    "outputs": [{"name": "y", "range": [0, 100], "terms": [{"name": "P", "tri": [-20, 0, 0]}, {"name": "Q", "tri": [90, 95, 100]}]}],
    "rules": ["if x0 is A then y is P", "if x0 is B then y is Q"]}), np.array([[0.01], [0.001], [0.1]]))


def _check_skfuzzy(spec, x):
    c, y, nf = _ours(spec, x)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        theirs = skfuzzy_eval(to_skfuzzy(spec, 2001), spec, x)
    h = _steps(spec)
    d = spec.defuzzification
    compare = ~nf & (_strength(c, x) >= 1e-6) & np.isfinite(theirs)
    for o, v in enumerate(spec.outputs):
        lo, hi = v.range
        nodes = np.linspace(lo, hi, spec.resolution)
        a = aggregated_set(c, x, o, nodes)
        g_lo, g_hi = cell_envelope(c, x, o, nodes)
        t = np.where(compare[:, o], theirs[:, o], lo)
        if d == "centroid" and spec.exact_centroid and c.exact_ok:
            tol = midpoint_error_bound(g_lo, g_hi, lo, hi, t)
        elif d == "centroid":
            tol = centroid_gap_bound(a, g_lo, g_hi, lo, hi, t, rule="linear")
        elif d == "bisector":
            tol = bisector_gap_bound(a, g_lo, g_hi, lo, hi, shift=1.0)
        else:  # mom / som / lom: the ends of a plateau are found to within one step of either grid
            tol = 1.5 * h[o]
        ok = ~compare[:, o] | (np.abs(y[:, o] - theirs[:, o]) <= tol)
        assert np.all(ok), (o, x, y[:, o], theirs[:, o], tol)


@settings(max_examples=8, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@example(case=POINT_MASS_AT_LO)
@example(case=(POINT_MASS_AT_LO[0].model_copy(update={"defuzzification": "bisector"}), POINT_MASS_AT_LO[1]))
@given(case=_skfuzzy_cases())
def test_mamdani_matches_scikit_fuzzy(case):
    """A few examples in the default run (building a scikit-fuzzy system costs ~1 s); more in the slow set."""
    _check_skfuzzy(*case)


@pytest.mark.slow
@settings(max_examples=200, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(case=_skfuzzy_cases())
def test_mamdani_matches_scikit_fuzzy_many(case):
    _check_skfuzzy(*case)


def _thesis_fiss():
    """(spec with exact centroid, 200 inputs inside the MFs' cover, our outputs, h) for the two shipped FISs."""
    from pathlib import Path

    from gfstool.spec.base import validate
    from gfstool.spec.yamlload import load_yaml

    root = Path(__file__).resolve().parents[2]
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
        yield spec, x, y, _steps(spec)


@pytest.mark.peers
def test_thesis_fiss_match_pyfuzzylite():
    """The two shipped FISs on a 200-point sweep: exact centroid vs pyfuzzylite's 2000 midpoints."""
    for spec, x, y, h in _thesis_fiss():
        fl = fuzzylite_eval(to_fuzzylite(spec, N_FL), spec, x)
        np.testing.assert_allclose(y, fl, rtol=0, atol=0.5 * h.max())


def test_thesis_fiss_match_scikit_fuzzy():
    """The same sweep vs scikit-fuzzy: input grid step 0.1 on x2 (the cart's corners 49.8, 50.1, 99.9, 100,
    100.1 on it), 0.012 on v2."""
    for spec, x, y, h in _thesis_fiss():
        sk = skfuzzy_eval(to_skfuzzy(spec, 2001, 1011), spec, x[:40])
        np.testing.assert_allclose(y[:40], sk, rtol=0, atol=0.01 * h.max())


# ---------------------------------------------------------------- hedges
def _hedged(draw, d: dict) -> dict:
    """Random fuzzylite hedge chains (0-2 words) on the clauses and conclusions of explicit mapping rules."""
    words = ["not", "somewhat", "very", "extremely", "seldom"]
    rules = []
    for r in d["rules"]:
        if isinstance(r, str):
            continue
        ante = {v: t if t == "any" else " ".join(draw(st.lists(st.sampled_from(words), max_size=2)) + [t])
                for v, t in r["if"].items()}
        then = {v: " ".join(draw(st.lists(st.sampled_from(words), max_size=2)) + [t]) for v, t in r["then"].items()}
        rules.append({**r, "if": ante, "then": then})
    return {**d, "rules": rules or [{"if": {d["inputs"][0]["name"]: "very " + d["inputs"][0]["terms"][0]["name"]},
                                     "then": {d["outputs"][0]["name"]: "seldom " + d["outputs"][0]["terms"][0]["name"]},
                                     "connective": "and", "weight": 1.0}]}


@pytest.mark.peers
@SETTINGS
@given(data=st.data())
def test_hedged_rules_match_pyfuzzylite(data):
    """Sugeno outputs (exact in both) and every rule's activation degree (weight x antecedent with its hedges)
    equal pyfuzzylite's on random hedged rules."""
    from fis_peers import to_fuzzylite_hedged
    from strategies import fis_dicts

    d = data.draw(fis_dicts(kind="sugeno", rules=("explicit",), and_=("min", "prod"), or_=("max", "probor"),
                            n_inputs=(1, 3), n_terms=(1, 3), allow_any=False))
    spec = FisSpec.model_validate(_hedged(data.draw, d))
    x = data.draw(fis_inputs(spec, n=(1, 5)))
    c, y, nf = _ours(spec, x)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        eng, source = to_fuzzylite_hedged(spec)
        theirs = fuzzylite_eval(eng, spec, x)
    scale = np.maximum(1.0, np.abs(theirs))
    ok = np.where(nf, y == np.array([o.default_value for o in spec.outputs]), np.abs(y - theirs) <= 1e-9 * scale)
    assert np.all(ok), (x, y, theirs, nf)
    w = firing(c, c.in_params[None], x[None])[0]  # (B, R)
    for k, rule in enumerate(eng.rule_blocks[0].rules):
        act = np.broadcast_to(np.asarray(rule.activation_degree, dtype=float), (len(x),))
        np.testing.assert_allclose(w[:, source[k]], act, rtol=0, atol=1e-12, err_msg=rule.text)


@pytest.mark.peers
def test_fll_with_carried_conclusion_hedges_reads_the_same_in_pyfuzzylite():
    """gfstool's FLL writer orders (or splits) conclusions so that fuzzylite's carry-over of a conclusion's
    hedged degree gives each output its own chain: pyfuzzylite reading the written file agrees."""
    import fuzzylite as fl

    from gfstool.formats import export

    spec = FisSpec.model_validate({
        "type": "sugeno", "defuzzification": "wtaver",
        "inputs": [{"name": "a", "range": [0, 1], "terms": [{"name": "S", "tri": [0, 0, 1]}, {"name": "B", "tri": [0, 1, 1]}]}],
        "outputs": [{"name": n, "range": [0, 1], "terms": [{"name": "L", "constant": [0.2]}, {"name": "H", "constant": [0.9]}]}
                    for n in ("u", "v", "z")],
        "rules": ["if a is S then u is very L and v is H and z is somewhat very L",
                  "if a is not extremely B then u is H and v is seldom L and z is extremely H with 0.5"]})
    x = np.linspace(0, 1, 23)[:, None]
    c, y, nf = _ours(spec, x)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        eng = fl.FllImporter().from_string(export(spec, "fll"))
        theirs = fuzzylite_eval(eng, spec, x)
    np.testing.assert_allclose(y, theirs, rtol=0, atol=1e-12)
