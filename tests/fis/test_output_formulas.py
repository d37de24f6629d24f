"""Function consequents that read other outputs (fuzzylite's ``diffFx = fabs(outputFx - trueFx)``): evaluated
after the outputs they read, a cycle refused naming it; and rules without a clause (``if x is any``) fire fully."""

from __future__ import annotations

import numpy as np
import pytest

from gfstool.fis import compile_fis, evaluate
from gfstool.fis.reference import evaluate_scalar
from gfstool.formats import export, import_text
from gfstool.spec.fis import FisSpec


def _spec(formulas: dict[str, str], order=("d", "u", "t")):
    outs = {"u": [{"name": "a", "constant": [0.8]}, {"name": "b", "constant": [-0.2]}]}
    outs |= {n: [{"name": "f", "type": "function", "formula": f}] for n, f in formulas.items()}
    return FisSpec.model_validate({
        "type": "sugeno", "defuzzification": "wtaver",
        "inputs": [{"name": "x", "range": [0.5, 10], "terms": [{"name": "lo", "tri": [0, 0, 10]}, {"name": "hi", "tri": [0, 10, 10]}]}],
        "outputs": [{"name": n, "range": [-1, 1], "terms": outs[n]} for n in order if n in outs],
        "rules": ["if x is lo then u is a", "if x is hi then u is b",
                  {"if": {"x": "any"}, "then": {n: "f" for n in formulas}}]})


def test_a_formula_reads_outputs_evaluated_before_it():
    spec = _spec({"t": "sin(x) / x", "d": "abs(u - t)"})  # d is declared first and read last
    assert compile_fis(spec).out_order == (1, 2, 0)
    x = np.linspace(0.5, 10, 13)[:, None]
    y = evaluate(compile_fis(spec), None, x)
    lo = 1 - (x[:, 0] - 0) / 10
    u = (lo * 0.8 + (1 - lo) * -0.2) / 1.0
    t = np.sin(x[:, 0]) / x[:, 0]
    np.testing.assert_allclose(y[:, 1], u, rtol=0, atol=1e-15)
    np.testing.assert_allclose(y[:, 2], t, rtol=0, atol=1e-15)
    np.testing.assert_allclose(y[:, 0], np.abs(u - t), rtol=0, atol=1e-15)
    for b in range(len(x)):
        np.testing.assert_allclose(evaluate_scalar(spec, x[b]), y[b], rtol=0, atol=1e-15)


def test_formulas_that_read_each_other_are_refused_naming_the_cycle():
    with pytest.raises(ValueError, match="formulas read each other in a cycle: (d -> t -> d|t -> d -> t)"):
        _spec({"t": "d + x", "d": "t * 2"})


def test_a_rule_without_clauses_always_fires_and_round_trips():
    spec = _spec({"t": "sin(x) / x", "d": "abs(u - t)"})
    x = np.linspace(0.5, 10, 7)[:, None]
    y = evaluate(compile_fis(spec), None, x)
    for fmt in ("fll", "yaml", "json"):
        back = import_text(export(spec, fmt), fmt)
        np.testing.assert_allclose(evaluate(compile_fis(back), None, x), y, rtol=0, atol=1e-15)
    assert "rule: if x is any then d is f and t is f" in export(spec, "fll") or \
        "rule: if x is any then t is f and d is f" in export(spec, "fll")
    with pytest.raises(ValueError, match="an 'or' rule needs at least one input clause"):
        FisSpec.model_validate({**spec.model_dump(by_alias=True),
                                "rules": [{"if": {"x": "any"}, "then": {"u": "a"}, "connective": "or"}]})
