"""Every reader maps MF types and operators through gfstool.fis.registry: each format name of each registry
entry is read back as that entry, and the new structures (Tsukamoto, hybrid, chained outputs, hedges) are
read or refused naming the line."""

from __future__ import annotations

import numpy as np
import pytest

from gfstool.errors import ParseError
from gfstool.fis import compile_fis, evaluate
from gfstool.fis.evaluate import firing
from gfstool.fis import registry as REG
from gfstool.formats import import_text

_FIS = """[System]
Name='t'
Type='mamdani'
NumInputs=1
NumOutputs=1
NumRules=1
AndMethod='{and_}'
OrMethod='{or_}'
ImpMethod='min'
AggMethod='{agg}'
DefuzzMethod='centroid'

[Input1]
Name='x'
Range=[0 10]
NumMFs=1
MF1='a':'{mf}',[{params}]

[Output1]
Name='y'
Range=[0 1]
NumMFs=1
MF1='b':'trimf',[0 0.5 1]

[Rules]
1, 1 (1) : 1
"""

_PARAMS = {"trimf": "1 2 3", "trapmf": "1 2 3 4", "gaussmf": "1 5", "gbellmf": "2 4 5", "sigmf": "2 5",
           "gauss2mf": "1 4 1 6", "dsigmf": "5 2 5 7", "psigmf": "2 3 -2 7", "pimf": "1 4 5 8", "smf": "1 8",
           "zmf": "1 8", "linsmf": "1 8", "linzmf": "1 8"}


@pytest.mark.parametrize("mf", sorted(_PARAMS))
def test_every_matlab_mf_is_read_through_the_registry(mf):
    spec = import_text(_FIS.format(and_="min", or_="max", agg="max", mf=mf, params=_PARAMS[mf]), "matlab", "t.fis")
    params = [float(v) for v in _PARAMS[mf].split()]
    assert (spec.inputs[0].terms[0].type, list(spec.inputs[0].terms[0].params)) == REG.from_format("matlab", mf, params)


def test_linzmf_is_a_falling_ramp():
    spec = import_text(_FIS.format(and_="min", or_="max", agg="max", mf="linzmf", params="2 6"), "matlab", "t.fis")
    t = spec.inputs[0].terms[0]
    assert (t.type, list(t.params)) == ("ramp", [6.0, 2.0])
    mu = REG.BY_NAME["ramp"].np(np.array(t.params), np.array([1.0, 4.0, 7.0]))
    assert np.allclose(mu, [1.0, 0.5, 0.0])  # MATLAB linzmf([2 6]) at 1, 4, 7


@pytest.mark.parametrize("and_,or_,agg", [("einstein_product", "einstein_sum", "hamacher_sum"),
                                          ("algebraic_product", "algebraic_sum", "bounded_sum"),
                                          ("hamacher_product", "drastic_sum", "probor"),
                                          ("bounded_difference", "bounded_sum", "einstein_sum")])
def test_octave_operator_names(and_, or_, agg):
    spec = import_text(_FIS.format(and_=and_, or_=or_, agg=agg, mf="trimf", params="0 5 10"), "matlab", "t.fis")
    assert spec.and_ == REG.operator_from("octave", "tnorm", and_)
    assert spec.or_ == REG.operator_from("octave", "snorm", or_)
    assert spec.aggregation == REG.operator_from("octave", "snorm", agg)


def test_an_unknown_octave_operator_names_the_line_and_the_known_names():
    with pytest.raises(ParseError, match=r"t\.fis:7: AndMethod 'eistein_product' is not supported; expected one"
                                         r" of .*einstein_product"):
        import_text(_FIS.format(and_="eistein_product", or_="max", agg="max", mf="trimf", params="0 5 10"),
                    "matlab", "t.fis")


def _fll(term: str, tnorm: str = "Minimum") -> str:
    return ("Engine: e\nInputVariable: x\n  range: 0 10\n" f"  term: a {term}\n"
            "OutputVariable: y\n  range: 0 1\n  aggregation: Maximum\n  defuzzifier: Centroid 101\n"
            "  term: b Triangle 0 0.5 1\n"
            f"RuleBlock: r\n  conjunction: {tnorm}\n  disjunction: Maximum\n  implication: Minimum\n"
            "  rule: if x is a then y is b\n")


@pytest.mark.parametrize("cls,params", [("Ramp", "1 8"), ("ZShape", "1 8"), ("SShape", "1 8"), ("Cosine", "5 4"),
                                        ("Concave", "3 5"), ("Rectangle", "2 6"), ("Spike", "5 4"),
                                        ("PiShape", "1 4 5 8"), ("Bell", "5 2 4"), ("GaussianProduct", "4 1 6 1"),
                                        ("SigmoidDifference", "2 5 5 7"), ("SigmoidProduct", "3 2 -2 7"),
                                        ("Discrete", "0 0 5 1 10 0"), ("Binary", "5 10")])
def test_every_fuzzylite_term_class_is_read_through_the_registry(cls, params):
    spec = import_text(_fll(f"{cls} {params}"), "fll", "t.fll")
    vals = [float(v) for v in params.split()]
    assert (spec.inputs[0].terms[0].type, list(spec.inputs[0].terms[0].params)) == REG.from_format("fll", cls, vals)
    # and the FCL reader takes fuzzylite's FCL spelling of the same term
    fcl = ("FUNCTION_BLOCK e\nVAR_INPUT\n x : REAL;\nEND_VAR\nVAR_OUTPUT\n y : REAL;\nEND_VAR\n"
           f"FUZZIFY x\n RANGE := (0 .. 10);\n TERM a := {cls} {params};\nEND_FUZZIFY\n"
           "DEFUZZIFY y\n RANGE := (0 .. 1);\n TERM b := Triangle 0 0.5 1;\n METHOD : COG;\nEND_DEFUZZIFY\n"
           "RULEBLOCK r\n RULE 1 : if x is a then y is b;\nEND_RULEBLOCK\nEND_FUNCTION_BLOCK\n")
    if cls == "Discrete":
        fcl = fcl.replace("Discrete 0 0 5 1 10 0", "(0, 0) (5, 1) (7, 0.5) (10, 0)")
        vals = [0, 0, 5, 1, 7, 0.5, 10, 0]
    got = import_text(fcl, "fcl", "t.fcl").inputs[0].terms[0]
    assert (got.type, list(got.params)) == REG.from_format("fll", cls, vals)


@pytest.mark.parametrize("name", ["EinsteinProduct", "HamacherProduct", "NilpotentMinimum", "DrasticProduct",
                                  "BoundedDifference"])
def test_fuzzylite_tnorms(name):
    assert import_text(_fll("Triangle 0 5 10", name), "fll", "t.fll").and_ == REG.operator_from("fll", "tnorm", name)


def test_fll_tsukamoto_and_chained_outputs():
    text = ("Engine: e\nInputVariable: x\n  range: 0 1\n  term: lo Ramp 1 0\n  term: hi Ramp 0 1\n"
            "OutputVariable: y\n  range: 0 1\n  aggregation: none\n  defuzzifier: WeightedAverage Automatic\n"
            "  term: up Ramp 0 1\n  term: down Ramp 1 0\n"
            "OutputVariable: z\n  range: 0 1\n  aggregation: Maximum\n  defuzzifier: Centroid 101\n"
            "  term: small Triangle 0 0 0.5\n  term: big Triangle 0.5 1 1\n"
            "RuleBlock: r\n  conjunction: Minimum\n  disjunction: Maximum\n  implication: Minimum\n"
            "  rule: if x is hi then y is up\n  rule: if x is lo then y is down\n"
            "  rule: if y is up then z is big\n")
    spec = import_text(text, "fll", "t.fll")
    assert spec.type == "hybrid" and spec.output_kind(spec.outputs[0]) == "tsukamoto"
    y = evaluate(compile_fis(spec), None, np.array([[0.25]]))[0]
    # hi = 0.25 -> up^-1(0.25) = 0.25; lo = 0.75 -> down^-1(0.75) = 0.25; weighted average 0.25
    assert abs(y[0] - 0.25) < 1e-12


@pytest.mark.parametrize("fmt,text", [
    ("fcl", "FUNCTION_BLOCK e\nVAR_INPUT\n x : REAL;\nEND_VAR\nVAR_OUTPUT\n y : REAL;\nEND_VAR\n"
            "FUZZIFY x\n RANGE := (0 .. 10);\n TERM a := Triangle 0 5 10;\nEND_FUZZIFY\n"
            "DEFUZZIFY y\n RANGE := (0 .. 10);\n TERM b := Triangle 0 5 10;\n METHOD : COG;\nEND_DEFUZZIFY\n"
            "RULEBLOCK r\n RULE 1 : if x is very a then y is b;\nEND_RULEBLOCK\nEND_FUNCTION_BLOCK\n"),
    ("matlab",
     _FIS.format(and_="min", or_="max", agg="max", mf="trimf", params="0 5 10").replace("1, 1 (1)", "1.2, 1 (1)")),
])
def test_hedges_are_read_as_fuzzylite_reads_them(fmt, text):
    """fuzzylite's rule text (FCL) and fuzzylite's .fis hedge code .2 are both 'very' (tests/fis/test_hedges.py)."""
    spec = import_text(text, fmt, f"t.{fmt}")
    assert spec.rules[0].if_ == {"x": "very a"}


def test_an_unknown_fis_hedge_code_is_refused_naming_the_line():
    text = _FIS.format(and_="min", or_="max", agg="max", mf="trimf", params="0 5 10").replace("1, 1 (1)", "1.7, 1 (1)")
    with pytest.raises(ParseError, match=r"t\.fis:\d+: antecedent index '1.7' has the fraction \.7, which is no hedge"):
        import_text(text, "matlab", "t.fis")


def test_fuzzylite_any_code_in_a_fis_rule_means_the_input_is_unused():
    text = _FIS.format(and_="min", or_="max", agg="max", mf="trimf", params="0 5 10")
    text = text.replace("NumRules=1", "NumRules=2").replace("1, 1 (1) : 1", "0.99, 1 (1) : 1\n1, 1 (1) : 1")
    spec = import_text(text, "matlab", "t.fis")
    # fuzzylite's 'if x is any then ...' (its FisImporter): degree 1, the rule always fires (a rule of zeros
    # is still skipped, as MATLAB does)
    assert len(spec.rules) == 2 and spec.rules[0].if_ == {"x": "any"} and spec.rules[1].if_ == {"x": "a"}
    w = firing(compile_fis(spec), compile_fis(spec).in_params[None], np.array([[[0.0], [5.0]]]))[0]
    np.testing.assert_array_equal(w[:, 0], [1.0, 1.0])
    zeros = text.replace("0.99, 1 (1) : 1", "0, 1 (1) : 1")
    assert len(import_text(zeros, "matlab", "t.fis").rules) == 1


def test_a_hybrid_fll_round_trips_through_fll_and_yaml_and_a_chained_rule_is_refused_by_index_formats():
    from gfstool.errors import ExportError
    from gfstool.formats import export

    text = ("Engine: e\nInputVariable: x\n  range: 0 1\n  term: lo Ramp 1 0\n  term: hi Ramp 0 1\n"
            "OutputVariable: y\n  range: 0 1\n  aggregation: none\n  defuzzifier: WeightedSum Automatic\n"
            "  term: up SShape 0 1\n  term: down Ramp 1 0\n"
            "OutputVariable: z\n  range: 0 1\n  aggregation: AlgebraicSum\n  defuzzifier: Centroid 101\n"
            "  term: small Triangle 0 0 0.5\n  term: big Cosine 0.7 0.6\n"
            "RuleBlock: r\n  conjunction: Minimum\n  disjunction: Maximum\n  implication: AlgebraicProduct\n"
            "  rule: if x is hi then y is up and z is big\n  rule: if x is lo then y is down and z is small\n")
    spec = import_text(text, "fll", "t.fll")
    x = np.linspace(0, 1, 11)[:, None]
    y = evaluate(compile_fis(spec), None, x)
    for fmt in ("fll", "yaml"):
        back = import_text(export(spec, fmt), fmt, f"t.{fmt}")
        assert back.type == "hybrid" and [o.defuzzification for o in back.outputs] == ["wtsum", "centroid"]
        assert np.allclose(evaluate(compile_fis(back), None, x), y, atol=1e-12, equal_nan=True)
    chained = import_text(text.replace("if x is lo then y is down and z is small",
                                       "if y is down then z is small"), "fll", "t.fll")
    with pytest.raises(ExportError, match="rule 2 reads output 'y'"):
        export(chained, "matlab")
