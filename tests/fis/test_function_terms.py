"""fuzzylite's Function terms: a formula of the inputs (and x, for an input term), compiled by gfstool.expr.
numpy evaluator == reference (the formula through expr's scalar source) == pyfuzzylite (peers); the numba
kernel refuses them with one line."""

from __future__ import annotations

import numpy as np
import pytest
from pydantic import ValidationError

from gfstool.errors import SpecError
from gfstool.fis import compile_fis, evaluate
from gfstool.fis.fast import evaluate_fast
from gfstool.fis.reference import evaluate_scalar
from gfstool.spec.fis import FisSpec

FIS = {"type": "sugeno", "defuzzification": "wtaver",
       "inputs": [{"name": "e", "range": [-1, 1], "terms": [
                      {"name": "N", "ramp": [0, -1]},
                      {"name": "F", "type": "function", "formula": "max(0, 1 - abs(x - 0.5 * d))"}]},
                  {"name": "d", "range": [-1, 1], "terms": [{"name": "A", "tri": [-1, 0, 1]}]}],
       "outputs": [{"name": "u", "range": [-2, 2], "terms": [
                       {"name": "K", "constant": [0.5]},
                       {"name": "G", "type": "function", "formula": "0.5 * e - 0.25 * d * d + sin(e)"}]}],
       "rules": ["if e is N then u is K", "if e is F and d is A then u is G"]}


def test_numpy_equals_reference():
    spec = FisSpec.model_validate(FIS)
    g = np.linspace(-1.2, 1.2, 13)
    x = np.stack(np.meshgrid(g, g), -1).reshape(-1, 2)
    y = evaluate(compile_fis(spec), None, x)
    ref = np.array([evaluate_scalar(spec, row) for row in x])
    np.testing.assert_allclose(y, ref, rtol=0, atol=1e-12)


def test_the_compiled_kernel_refuses_them():
    with pytest.raises(SpecError, match="numpy evaluator only"):
        evaluate_fast(compile_fis(FisSpec.model_validate(FIS)), None, np.zeros((1, 2)))


@pytest.mark.parametrize("change,msg", [
    (lambda d: d["outputs"][0]["terms"][1].update(formula="e + q"), "q"),
    (lambda d: d["outputs"][0]["terms"][1].update(formula="x + e"), "x"),
    (lambda d: d["outputs"][0]["terms"][1].pop("formula"), "takes a formula"),
    (lambda d: d["inputs"][0]["terms"][0].update(formula="x"), "formula is for function terms"),
])
def test_bad_formulas_are_refused_naming_the_field(change, msg):
    import copy

    data = copy.deepcopy(FIS)
    change(data)
    with pytest.raises(ValidationError) as exc:
        FisSpec.model_validate(data)
    assert "formula" in str(exc.value) and msg in str(exc.value)


@pytest.mark.peers
def test_equals_pyfuzzylite():
    import fuzzylite as fl  # peers environment: missing is a failure, not a skip
    fll = """Engine: f
InputVariable: e
  range: -1.0 1.0
  term: N Ramp 0.0 -1.0
  term: F Function max(0, 1 - abs(x - 0.5 * d))
InputVariable: d
  range: -1.0 1.0
  term: A Triangle -1.0 0.0 1.0
OutputVariable: u
  range: -2.0 2.0
  aggregation: none
  defuzzifier: WeightedAverage TakagiSugeno
  default: nan
  term: K Constant 0.5
  term: G Function 0.5 * e - 0.25 * d * d + sin(e)
RuleBlock: rules
  conjunction: Minimum
  disjunction: Maximum
  implication: none
  activation: General
  rule: if e is N then u is K
  rule: if e is F and d is A then u is G
"""
    engine = fl.FllImporter().from_string(fll)
    for v in engine.variables:  # a Function term reads the engine's variables
        for t in v.terms:
            if isinstance(t, fl.Function):
                t.engine = engine
                t.load()
    spec = FisSpec.model_validate(FIS)
    rng = np.random.default_rng(1)
    x = rng.uniform(-1, 1, (40, 2))
    got = evaluate(compile_fis(spec), None, x)[:, 0]
    want = []
    for row in x:
        engine.input_variable("e").value = row[0]
        engine.input_variable("d").value = row[1]
        engine.process()
        want.append(float(engine.output_variable("u").value))
    ok = np.isfinite(want)
    assert ok.sum() > 20
    np.testing.assert_allclose(got[ok], np.array(want)[ok], rtol=0, atol=1e-12)
