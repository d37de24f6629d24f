"""Hedges in rules (gfstool.fis.hedges): fuzzylite's definitions, the three evaluators agree on random hedged
rules, and every format either writes them so that they read back the same or refuses naming the rule."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st

from gfstool.errors import ExportError
from gfstool.fis import compile_fis, evaluate
from gfstool.fis import hedges as HG
from gfstool.fis.fast import evaluate_fast
from gfstool.fis.reference import evaluate_scalar
from gfstool.formats import export, import_text
from gfstool.spec.fis import FisSpec
from strategies import fis_dicts, fis_inputs

_TWO = [{"name": "S", "tri": [0, 0, 1]}, {"name": "B", "tri": [0, 1, 1]}]


def _spec(rules, kind="sugeno", outputs=None):
    terms = ([{"name": "L", "constant": [0.2]}, {"name": "H", "constant": [0.9]}] if kind == "sugeno"
             else [{"name": "L", "tri": [0, 0, 0.5]}, {"name": "H", "tri": [0.5, 1, 1]}])
    outs = outputs or ["u", "v"]
    return FisSpec.model_validate({
        "type": kind, "defuzzification": "wtaver" if kind == "sugeno" else "centroid",
        "inputs": [{"name": "a", "range": [0, 1], "terms": _TWO}, {"name": "b", "range": [0, 1], "terms": _TWO}],
        "outputs": [{"name": o, "range": [0, 1], "terms": terms} for o in outs], "rules": rules})


def test_definitions_are_fuzzylites():
    """fuzzylite 6.0 src/hedge/*.cpp at degrees on both sides of 0.5 (extremely and seldom switch there)."""
    m = np.array([0.0, 0.09, 0.5, 0.64, 1.0])
    want = {
        "not": 1 - m,
        "somewhat": np.sqrt(m),
        "very": m ** 2,
        "extremely": np.array([0.0, 2 * 0.09 ** 2, 0.5, 1 - 2 * 0.36 ** 2, 1.0]),
        "seldom": np.array([0.0, math.sqrt(0.045), 0.5, 1 - math.sqrt(0.18), 1.0]),
        "any": np.ones(5),
    }
    for h, y in want.items():
        np.testing.assert_allclose(HG.np_hedge(HG.CODE[h], m), y, rtol=0, atol=1e-15, err_msg=h)
        np.testing.assert_allclose([HG.nb_hedge(HG.CODE[h], v) for v in m], y, rtol=0, atol=1e-15, err_msg=h)


def test_chain_applies_from_the_term_outwards():
    """'not very S' is not(very(mu)) = 1 - mu^2; 'very not S' is (1 - mu)^2 (fuzzylite's reverse order)."""
    for text, f in (("not very S", lambda m: 1 - m * m), ("very not S", lambda m: (1 - m) ** 2),
                    ("not any", lambda m: 0.0 * m), ("very very S", lambda m: m ** 4)):
        spec = _spec([f"if a is {text} then u is H", "if a is B then u is L"], outputs=["u"])
        x = np.array([[0.3, 0.5]])
        mu_s, mu_b = 0.7, 0.3
        w = f(np.float64(mu_s))
        want = (w * 0.9 + mu_b * 0.2) / (w + mu_b)
        for y in (evaluate(compile_fis(spec), None, x), evaluate_fast(compile_fis(spec), None, x),
                  [evaluate_scalar(spec, x[0])]):
            assert abs(float(np.asarray(y)[0, 0]) - want) < 1e-12, (text, y, want)


def test_conclusion_hedge_applies_to_that_output_only():
    spec = _spec(["if a is S then u is very H and v is H", "if a is B then u is L and v is L"])
    x = np.array([[0.4, 0.0]])
    w1, w2 = 0.6 ** 2, 0.4
    y = evaluate(compile_fis(spec), None, x)[0]
    assert abs(y[0] - (w1 * 0.9 + w2 * 0.2) / (w1 + w2)) < 1e-12
    assert abs(y[1] - (0.6 * 0.9 + w2 * 0.2) / (0.6 + w2)) < 1e-12
    np.testing.assert_allclose(evaluate_fast(compile_fis(spec), None, x)[0], y, rtol=0, atol=1e-14)


def test_spec_errors_name_the_clause():
    with pytest.raises(ValueError, match=r"unknown hedge 'verry' \(did you mean 'very'\?\)"):
        _spec(["if a is verry S then u is H"])
    with pytest.raises(ValueError, match="a consequent names a term"):
        _spec([{"if": {"a": "S"}, "then": {"u": "not any"}}])
    with pytest.raises(ValueError, match="'any' ends a clause"):
        _spec(["if a is any very S then u is H"])


def _hedge_rules(draw, data: dict) -> dict:
    """Random hedge chains (0-2 hedges, sometimes '<hedges> any') on the explicit rules of a fis_dicts draw."""
    words = list(HG.HEDGES[:-1])
    rules = []
    for r in data["rules"]:
        if isinstance(r, str):
            rules.append(r)
            continue
        r = dict(r)
        ante = {}
        for v, t in r["if"].items():
            chain = draw(st.lists(st.sampled_from(words), max_size=2))
            if t != "any" and draw(st.integers(0, 7)) == 0:
                ante[v] = " ".join((chain or ["not"]) + ["any"])  # a lone 'any' is 'not used', no clause
            else:
                ante[v] = t if t == "any" else " ".join(chain + [t])
        r["if"] = ante
        r["then"] = {v: " ".join(draw(st.lists(st.sampled_from(words), max_size=2)) + [t]) for v, t in r["then"].items()}
        rules.append(r)
    return {**data, "rules": rules}


_MAMDANI = dict(kind=("mamdani",), defuzzification=("centroid", "wtaver"))
_SUGENO = dict(kind=("sugeno",))


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
@given(data=st.data(), kw=st.sampled_from([_MAMDANI, _SUGENO]))
@example(data=None, kw=_SUGENO)
def test_numpy_numba_reference_agree_on_hedged_rules(data, kw):
    if data is None:  # the @example: 'x is not any' is the constant 0, an OR rule then takes the other clause
        spec = _spec(["if a is not any or b is seldom B then u is somewhat H", "if a is extremely S then u is L"],
                     outputs=["u"])
        x = np.array([[0.2, 0.7], [1.5, -0.5]])
    else:
        # min / max select an operand: the three evaluators' firing strengths are the same doubles, so what is
        # compared is the hedges' own arithmetic (prod / probor: see test_seldom_turns_one_ulp_of_probor_into_...)
        d = data.draw(fis_dicts(rules=("explicit",), exact_centroid=(False,), and_=("min",), or_=("max",), **kw))
        spec = FisSpec.model_validate(_hedge_rules(data.draw, d))
        x = data.draw(fis_inputs(spec, n=(1, 5)))
    c = compile_fis(spec)
    y = evaluate(c, None, x)
    yf = evaluate_fast(c, None, x)
    lo = np.array([o.range[0] for o in spec.outputs])
    hi = np.array([o.range[1] for o in spec.outputs])
    scale = np.maximum.reduce([np.ones_like(lo), np.abs(lo), np.abs(hi)])
    np.testing.assert_allclose(yf, y, rtol=0, atol=1e-9 * scale.max())
    for b in range(len(x)):
        ref = np.array(evaluate_scalar(spec, x[b]))
        np.testing.assert_allclose(y[b], ref, rtol=0, atol=1e-9 * scale.max(), err_msg=str(x[b]))


def test_fll_reads_fuzzylites_carried_conclusion_hedges_and_writes_them_back():
    """fuzzylite's Consequent::modify carries a conclusion's hedged degree on to the next conclusions; the reader
    turns that into each conclusion's own chain, the writer back into what fuzzylite reads the same way."""
    spec = _spec(["if a is S then u is very L and v is H"])
    fll = export(spec, "fll")
    rule_lines = [ln.strip() for ln in fll.splitlines() if ln.strip().startswith("rule:")]
    # v is H unhedged cannot follow 'u is very L' (it would get very(w)): it is written first
    assert rule_lines == ["rule: if a is S then v is H and u is very L"], rule_lines
    back = import_text(fll, "fll")
    assert back.rules[0].then == {"v": "H", "u": "very L"}
    text = fll.replace("rule: if a is S then v is H and u is very L", "rule: if a is S then u is very L and v is H")
    assert import_text(text, "fll").rules[0].then == {"u": "very L", "v": "very H"}
    two = _spec(["if a is S then u is very L and v is somewhat H"])
    lines = [ln.strip() for ln in export(two, "fll").splitlines() if ln.strip().startswith("rule:")]
    assert len(lines) == 2  # neither chain extends the other: two rules with the same antecedent
    x = np.random.default_rng(3).uniform(0, 1, (50, 2))
    for s in (spec, two):
        again = import_text(export(s, "fll"), "fll")
        np.testing.assert_allclose(evaluate(compile_fis(again), None, x), evaluate(compile_fis(s), None, x),
                                   rtol=0, atol=1e-15)


def test_fuzzylite_fcl_round_trip_and_refusals():
    spec = _spec(["if a is not very S or b is seldom B then u is extremely L and v is H with 0.5",
                  "if a is B then u is H"], kind="mamdani")
    back = import_text(export(spec, "fcl", dialect="fuzzylite"), "fcl")
    x = np.random.default_rng(4).uniform(0, 1, (50, 2))
    np.testing.assert_allclose(evaluate(compile_fis(back), None, x), evaluate(compile_fis(spec), None, x),
                               rtol=0, atol=1e-15)
    for fmt, opts, words in (("fcl", {}, "iec dialect"), ("matlab", {}, "MATLAB has no hedges"),
                             ("fml", {}, "IEEE 1855"), ("python", {}, "hedges")):
        with pytest.raises(ExportError) as err:
            export(spec, fmt, **opts)
        msg = str(err.value)
        assert "\n" not in msg and words in msg, msg
        if fmt != "python":
            assert "rule 1 uses hedges (extremely, not, seldom, very)" in msg, msg


def test_matlab_reads_fuzzylites_hedge_codes():
    """fuzzylite's FisImporter: .01 seldom, .05 somewhat, .2 very, .3 extremely, .4 very very, negative: not."""
    head = ("[System]\nName='h'\nType='sugeno'\nNumInputs=1\nNumOutputs=2\nNumRules=1\nAndMethod='min'\n"
            "OrMethod='max'\nImpMethod='prod'\nAggMethod='sum'\nDefuzzMethod='wtaver'\n\n[Input1]\nName='a'\n"
            "Range=[0 1]\nNumMFs=2\nMF1='S':'trimf',[0 0 1]\nMF2='B':'trimf',[0 1 1]\n\n")
    outs = "".join(f"[Output{k}]\nName='{n}'\nRange=[0 1]\nNumMFs=1\nMF1='L':'constant',[0.5]\n\n"
                   for k, n in ((1, "u"), (2, "v")))
    for code, value in (("-1.30", "not extremely S"), ("2.01", "seldom B"), ("1.05", "somewhat S"),
                        ("2.40", "very very B"), ("-2.2", "not very B")):
        spec = import_text(head + outs + f"[Rules]\n{code}, 1.2 1 (1) : 1\n", "matlab")
        assert spec.rules[0].if_ == {"a": value}
        assert spec.rules[0].then == {"u": "very L", "v": "very L"}  # fuzzylite carries 'very' on to v
    with pytest.raises(Exception, match=r"fraction \.7, which is no hedge code"):
        import_text(head + outs + "[Rules]\n1.7, 1 1 (1) : 1\n", "matlab")


def test_seldom_turns_one_ulp_of_probor_into_sqrt_of_an_ulp():
    """Found by the hedged-rules property test (with probor): 'x0 is not T0 or x1 is not T0' fires 1 exactly in
    the numpy evaluator (probor in log space, log1p(-1) = -inf) and 1 - 1.1e-16 in the reference (a + b - ab,
    one rounding of 1 + b), both within an ulp of the exact 1; the conclusion 'not seldom T0' maps a degree
    1 - d to sqrt(d / 2), so the rule's weight is 0 against <= sqrt(2^-53) = 1.05e-8, and the Sugeno wtsum
    output moves by at most that times |z| (z = 18.791 at the clipped inputs). Hedged rules are compared with
    min / max (exact) in the property test; this bound is the one for probor."""
    terms0 = [{"name": "T0", "type": "tri", "params": [-8.997, -8.991, -8.841]}]
    spec = FisSpec.model_validate({
        "type": "sugeno", "and": "min", "or": "probor", "defuzzification": "wtsum", "clip_inputs": True,
        "inputs": [{"name": "x0", "range": [-9.0, -8.7], "terms": terms0},
                   {"name": "x1", "range": [1.5, 1.8],
                    "terms": [{"name": "T0", "type": "gbell", "params": [0.030000000000000006, 0.5, 1.683]}]}],
        "outputs": [{"name": "y0", "range": [3.5, 3.8],
                     "terms": [{"name": "T0", "type": "linear", "params": [-2.0, -2.0, 3.791]}]}],
        "rules": [{"if": {"x0": "not T0", "x1": "not T0"}, "then": {"y0": "not seldom T0"}, "connective": "or"},
                  "if x1 is T0 then y0 is T0"]})
    x = np.array([[-9.075, 1.59]])
    c = compile_fis(spec)
    y = evaluate(c, None, x)[0, 0]
    # numpy and the kernel fold probor in log space alike: they agree to the property test's 1e-9 x output scale
    assert abs(evaluate_fast(c, None, x)[0, 0] - y) <= 1e-9 * 3.8
    z = -2.0 * -9.0 - 2.0 * 1.59 + 3.791
    gap = abs(evaluate_scalar(spec, x[0])[0] - y)
    assert 0.0 < gap <= math.sqrt(2.0 ** -53) * abs(z), gap  # not 0: the reference does round
