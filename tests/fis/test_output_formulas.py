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


_FLL = ("Engine: e\nInputVariable: x\n  range: 0 1\n  term: A Triangle 0 0 1\n  term: B Triangle 0 1 1\n"
        "  term: C Triangle 0.2 0.5 0.8\nInputVariable: z\n  range: 0 1\n  term: Z Triangle 0 0.5 1\n"
        "OutputVariable: y\n  range: 0 1\n  aggregation: {agg}\n  defuzzifier: Centroid 101\n  default: nan\n"
        "  term: lo Triangle 0 0 0.5\n  term: hi Triangle 0.5 1 1\n"
        "RuleBlock: r\n  conjunction: Minimum\n  disjunction: Maximum\n  implication: Minimum\n"
        "  rule: if x is A {conn} x is very C {conn} z is Z then y is lo with 0.75\n  rule: if x is B then y is hi\n")


def test_a_variable_twice_in_an_or_rule_is_read_as_one_rule_per_clause():
    spec = import_text(_FLL.format(agg="Maximum", conn="or"), "fll", "t.fll")
    assert [r.if_ for r in spec.rules] == [{"x": "A"}, {"x": "very C"}, {"z": "Z"}, {"x": "B"}]
    assert {r.weight for r in spec.rules[:3]} == {0.75}
    x = np.random.default_rng(5).uniform(0, 1, (40, 2))
    from gfstool.fis.evaluate import firing

    c = compile_fis(spec)
    w = firing(c, c.in_params[None], x[None])[0]
    a, b = np.maximum(1 - x[:, 0], 0), np.minimum(x[:, 0], 1)
    cc = np.clip(np.minimum((x[:, 0] - 0.2) / 0.3, (0.8 - x[:, 0]) / 0.3), 0, 1) ** 2
    zz = np.clip(np.minimum(x[:, 1] / 0.5, (1 - x[:, 1]) / 0.5), 0, 1)
    # max over the split rules is the 'or' rule's strength: max(A, very C, Z) * 0.75
    np.testing.assert_allclose(w[:, :3].max(axis=1), 0.75 * np.maximum.reduce([a, cc, zz]), rtol=0, atol=1e-15)
    np.testing.assert_allclose(w[:, 3], b, rtol=0, atol=1e-15)


@pytest.mark.parametrize("agg,conn,why", [("Maximum", "and", "an 'and' rule"),
                                          ("AlgebraicSum", "or", "not Mamdani with max aggregation")])
def test_a_variable_twice_is_refused_where_splitting_is_not_exact(agg, conn, why):
    from gfstool.errors import ParseError

    with pytest.raises(ParseError, match=rf"t\.fll:21: input 'x' appears twice in one rule.*{why}"):
        import_text(_FLL.format(agg=agg, conn=conn), "fll", "t.fll")
