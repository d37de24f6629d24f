"""fuzzylite's chained outputs: a rule whose antecedent is another output's term (its activation), evaluated
in dependency order; a cycle is refused. numpy == numba == reference, and == pyfuzzylite (peers)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from pydantic import ValidationError

from gfstool.fis import compile_fis, evaluate
from gfstool.fis.fast import evaluate_fast
from gfstool.fis.reference import evaluate_scalar
from gfstool.spec.fis import FisSpec


def _spec(and_="min", or_="max", agg="sum", out_terms=None, extra_rules=()):
    out_terms = out_terms or [{"name": "LOW", "constant": [0.0]}, {"name": "HIGH", "constant": [1.0]}]
    return FisSpec.model_validate({
        "type": "sugeno", "and": and_, "or": or_, "aggregation": agg, "defuzzification": "wtaver",
        "group_terms": True,
        "inputs": [{"name": "x", "range": [0, 1], "terms": [{"name": "A", "ramp": [1, 0]}, {"name": "B", "ramp": [0, 1]}]},
                   {"name": "z", "range": [0, 1], "terms": [{"name": "C", "tri": [0, 0.5, 1]}]}],
        "outputs": [{"name": "Power", "range": [0, 1], "terms": out_terms},
                    {"name": "InversePower", "range": [0, 1], "terms": out_terms},
                    {"name": "Third", "range": [0, 1], "terms": out_terms}],
        "rules": ["if x is A then Power is LOW", "if x is B then Power is HIGH with 0.8",
                  "if Power is LOW then InversePower is HIGH", "if Power is HIGH then InversePower is LOW",
                  "if InversePower is not HIGH or z is C then Third is HIGH",
                  "if InversePower is HIGH and z is C then Third is LOW", *extra_rules]})


@settings(max_examples=60, deadline=None)
@given(and_=st.sampled_from(["min", "prod", "einstein", "hamacher"]),
       or_=st.sampled_from(["max", "probor", "einstein_sum", "bounded_sum"]),
       agg=st.sampled_from(["sum", "max", "probor"]),
       x=st.lists(st.tuples(st.floats(0, 1), st.floats(0, 1)), min_size=1, max_size=5))
def test_numpy_numba_reference_agree(and_, or_, agg, x):
    spec = _spec(and_, or_, agg)
    c = compile_fis(spec)
    assert c.n_levels == 3
    x = np.array(x)
    y = evaluate(c, None, x)
    ref = np.array([evaluate_scalar(spec, row) for row in x])
    np.testing.assert_allclose(y, ref, rtol=0, atol=1e-12)
    np.testing.assert_allclose(evaluate_fast(c, None, x), y, rtol=0, atol=1e-12)


def test_the_chain_by_hand():
    """x = 0.25: A = 0.75, B = 0.25; Power: LOW 0.75, HIGH 0.8 * 0.25 = 0.2 -> 0.2 / 0.95;
    InversePower: HIGH 0.75 (from Power LOW), LOW 0.2 -> 0.75 / 0.95."""
    y = evaluate(compile_fis(_spec()), None, np.array([[0.25, 0.0]]))[0]
    assert y[0] == pytest.approx(0.2 / 0.95, abs=1e-15)
    assert y[1] == pytest.approx(0.75 / 0.95, abs=1e-15)


@pytest.mark.parametrize("rules,cycle", [
    (["if x is A then Power is LOW", "if Power is LOW then Power is HIGH"], "Power -> Power"),
    (["if x is A then Power is LOW", "if Power is LOW then InversePower is HIGH",
      "if InversePower is HIGH then Third is LOW", "if Third is LOW then Power is HIGH"], "cycle"),
])
def test_a_cycle_is_refused_naming_it(rules, cycle):
    data = _spec().model_dump(by_alias=True)
    data["rules"] = rules
    with pytest.raises(ValidationError) as exc:
        FisSpec.model_validate(data)
    msg = str(exc.value)
    assert "outputs form a cycle" in msg and cycle in msg


@pytest.mark.peers
def test_equals_pyfuzzylite():
    import fuzzylite as fl  # peers environment: missing is a failure, not a skip
    fll = """Engine: chained
InputVariable: x
  range: 0.0 1.0
  term: A Ramp 1.0 0.0
  term: B Ramp 0.0 1.0
InputVariable: z
  range: 0.0 1.0
  term: C Triangle 0.0 0.5 1.0
"""
    for name in ("Power", "InversePower", "Third"):
        fll += f"""OutputVariable: {name}
  range: 0.0 1.0
  aggregation: none
  defuzzifier: WeightedAverage TakagiSugeno
  default: nan
  term: LOW Constant 0.0
  term: HIGH Constant 1.0
"""
    fll += """RuleBlock: rules
  conjunction: Minimum
  disjunction: Maximum
  implication: none
  activation: General
  rule: if x is A then Power is LOW
  rule: if x is B then Power is HIGH with 0.8
  rule: if Power is LOW then InversePower is HIGH
  rule: if Power is HIGH then InversePower is LOW
  rule: if InversePower is not HIGH or z is C then Third is HIGH
  rule: if InversePower is HIGH and z is C then Third is LOW
"""
    engine = fl.FllImporter().from_string(fll)
    spec = _spec()
    rng = np.random.default_rng(0)
    x = rng.uniform(0, 1, (50, 2))
    got = evaluate(compile_fis(spec), None, x)
    for row, g in zip(x, got):
        engine.input_variable("x").value = row[0]
        engine.input_variable("z").value = row[1]
        engine.process()
        want = [float(engine.output_variable(n).value) for n in ("Power", "InversePower", "Third")]
        np.testing.assert_allclose(g, want, rtol=0, atol=1e-12)
