"""Round trips through every importable format, refusals, reader variants and parse errors."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from gfstool.errors import ExportError, ParseError, SpecError
from gfstool.fis import compile_fis, evaluate
from gfstool.formats import EXPORT_ONLY, FORMATS, IMPORTABLE, detect, export, import_text, normalize
from gfstool.formats import fcl, matlab
from gfstool.spec.fis import FisSpec
from strategies import fis_inputs, fis_specs
from test_formats_helpers import bundled_examples, export_or_refusal

SPECS = bundled_examples()
ROUND_TRIP = [("matlab", {}), ("fll", {}), ("fcl", {"dialect": "iec"}), ("fcl", {"dialect": "fuzzylite"}),
              ("fml", {}), ("json", {})]


def test_registry():
    assert set(FORMATS) == {"matlab", "fll", "fcl", "fml", "json", "yaml", "thesis", "c", "python"}
    assert set(EXPORT_ONLY) == {"c", "python"}
    assert set(IMPORTABLE) == {"matlab", "fll", "fcl", "fml", "json", "yaml", "thesis"}
    with pytest.raises(SpecError, match="export-only"):
        import_text("int x;", "c")
    with pytest.raises(SpecError, match="unknown format"):
        export(SPECS["fan"], "yaml2")


@pytest.mark.parametrize("fmt,opts", ROUND_TRIP, ids=lambda v: str(v))
@pytest.mark.parametrize("name", sorted(SPECS))
def test_examples_round_trip(name, fmt, opts):
    spec = SPECS[name]
    text = export_or_refusal(spec, fmt, **opts)
    if text is None:
        return
    back = import_text(text, fmt, f"{name}.{fmt}")
    want = spec if fmt == "json" else normalize(spec)
    assert back == want
    assert detect(text, "") == fmt
    x = np.random.default_rng(0).uniform(-0.2, 1.2, (50, len(spec.inputs)))
    lo = np.array([v.range[0] for v in spec.inputs])
    hi = np.array([v.range[1] for v in spec.inputs])
    x = lo + (hi - lo) * x
    _same_outputs(back, spec, x)


def test_json_is_exact_for_grid_rules():
    spec = SPECS["fan"]
    assert import_text(export(spec, "json"), "json") == spec


def _export_or_expected_refusal(spec, fmt, opts):
    try:
        return export(spec, fmt, **opts)
    except ExportError as exc:
        msg = str(exc)
        assert msg.startswith(f"{fmt}:"), msg  # names the format and the feature
        return None


@settings(max_examples=150, deadline=None, suppress_health_check=list(HealthCheck))
@given(data=st.data(), which=st.sampled_from(ROUND_TRIP))
def test_random_round_trip(data, which):
    fmt, opts = which
    spec = data.draw(fis_specs())
    text = _export_or_expected_refusal(spec, fmt, opts)
    if text is None:
        return
    back = import_text(text, fmt)
    assert back == (spec if fmt == "json" else normalize(spec))
    x = data.draw(fis_inputs(spec, n=(1, 4)))
    _same_outputs(back, spec, x)


def _same_outputs(a, b, x):
    """Equal outputs up to summation order (a grid's dropped empty cells change the pairwise sums)."""
    ya, yb = evaluate(compile_fis(a), None, x), evaluate(compile_fis(b), None, x)
    np.testing.assert_allclose(ya, yb, rtol=1e-12, atol=1e-12 * max(1.0, float(np.max(np.abs(yb)))))


def test_normalize_keeps_outputs():
    spec = SPECS["cart"]
    x = np.array([[10.0, -1.0], [50.0, 0.1], [100.05, 3.0]])
    np.testing.assert_array_equal(evaluate(compile_fis(normalize(spec)), None, x), evaluate(compile_fis(spec), None, x))


# --------------------------------------------------------------------------------------- refusals
def _spec(**kw) -> FisSpec:
    data = {"name": "t", "inputs": [{"name": "x", "range": [0, 1], "terms": [
        {"name": "A", "tri": [0, 0, 1]}, {"name": "B", "gbell": [0.2, 2, 0.5]}]}],
        "outputs": [{"name": "y", "range": [0, 1], "terms": [{"name": "L", "tri": [0, 0.5, 1]}]}],
        "rules": ["if x is A then y is L"]}
    data.update(kw)
    return FisSpec.model_validate(data)


def test_fcl_refuses_gbell_naming_the_term():
    with pytest.raises(ExportError, match=r"x\.B \(gbell\)"):
        fcl.to_string(_spec())


def test_fcl_refuses_sugeno_linear():
    spec = _spec(type="sugeno", defuzzification="wtaver",
                 outputs=[{"name": "y", "range": [0, 1], "terms": [{"name": "L", "linear": [1, 0]}]}])
    with pytest.raises(ExportError, match=r"y\.L is a Sugeno linear"):
        fcl.to_string(spec, dialect="fuzzylite")


def test_fcl_refuses_inner_vertical_edge_and_iec_sum():
    spec = _spec(inputs=[{"name": "x", "range": [0, 1], "terms": [{"name": "A", "trap": [0.2, 0.2, 0.5, 0.7]}]}])
    with pytest.raises(ExportError, match="vertical edge"):
        fcl.to_string(spec)
    with pytest.raises(ExportError, match="aggregation 'sum'"):
        fcl.to_string(_spec(inputs=[{"name": "x", "range": [0, 1], "terms": [{"name": "A", "tri": [0, 0, 1]}]}],
                            aggregation="sum"), dialect="iec")


@pytest.mark.parametrize("fmt", ["matlab", "fll", "fcl", "fml"])
def test_mamdani_wtaver_refused(fmt):
    spec = _spec(defuzzification="wtaver", inputs=[{"name": "x", "range": [0, 1], "terms": [{"name": "A", "tri": [0, 0, 1]}]}])
    with pytest.raises(ExportError, match="wtaver"):
        export(spec, fmt)


def test_fml_refuses_gbell():
    with pytest.raises(ExportError, match=r"x\.B \(gbell\)"):
        export(_spec(), "fml")


def test_unknown_fcl_dialect():
    with pytest.raises(ExportError, match="dialect"):
        fcl.to_string(SPECS["fan"], dialect="jfuzzylogic")


# --------------------------------------------------------------------------- MATLAB specifics
def test_matlab_writes_version_compact_and_outward_shoulders():
    text = matlab.to_string(SPECS["fan"])
    assert "Version=2.0" in text and "Name='fan'" in text and " = " not in text
    assert "MF1='Cool':'trapmf',[-10 0 55 65]" in text  # foot moved outside [0, 100]
    assert "MF3='High':'trimf',[0.25 1 1.75]" in text


def test_matlab_reads_matlab_variants():
    text = """% $Revision: 1.1 $
[System]
Name = 'tip'
Type = 'mamdani'
NumInputs = 1
NumOutputs = 1
NumRules = 2
AndMethod = 'min'
OrMethod = 'max'
ImpMethod = 'min'
AggMethod = 'max'
DefuzzMethod = 'centroid'

[Input1]
Name = 'service'
Range = [0 10]
NumMFs = 2
MF1 = 'poor':'gbellmf',[2 4 0 0]
MF2 = 'good':'trapmf',[0 0 1 3]

[Output1]
Name = 'tip'
Range = [0 30]
NumMFs = 1
MF1 = 'cheap':'trimf',[0 5 10]

[Rules]
1, 1 (1) : 1
-2.000 , 1.000 (0.500) : 2
"""
    spec = matlab.from_string(text, "tip.fis")
    assert spec.inputs[0].terms[0].params == [2, 4, 0]
    assert spec.inputs[0].terms[1].params == [0, 0, 1, 3]
    assert spec.rules[1].if_ == {"service": "not good"} and spec.rules[1].weight == 0.5
    assert spec.outputs[0].default == 15  # MATLAB's no-rule value: mid-range


@pytest.mark.parametrize("text,line,what", [
    ("[System]\nName='a'\nType='fuzzy'\nNumInputs=1\nNumOutputs=1\n", 3, "Type"),
    ("[System]\nName='a'\nType='mamdani'\nNumInputs=1\nNumOutputs=1\n\n[Input1]\nName='x'\nRange=[0 1]\nNumMFs=1\n"
     "MF1='A':'foomf',[0 1]\n", 11, "MF type 'foomf'"),
    ("[System]\nName='a'\nType='mamdani'\nNumInputs=1\nNumOutputs=1\n\n[Input1]\nName='x'\nRange=[0 1]\nNumMFs=1\n"
     "MF1='A':'trimf',[0 1 2]\n\n[Output1]\nName='y'\nRange=[0 1]\nNumMFs=1\nMF1='B':'trimf',[0 0.5 1]\n\n[Rules]\n"
     "1, 1 (1) 1\n", 20, "expected a rule"),
    ("[System]\nName='a'\nType='mamdani'\nBogus=1\n", 4, "unknown \\[System\\] key"),
])
def test_matlab_parse_errors_name_line(text, line, what):
    with pytest.raises(ParseError, match=rf"t\.fis:{line}: .*{what}"):
        matlab.from_string(text, "t.fis")


@pytest.mark.parametrize("fmt,text,line,what", [
    ("fll", "Engine: e\nInputVariable: x\n  range: 0 1\n  term: A Wedge 0 1\n", 4, "term class 'Wedge'"),
    ("fll", "Engine: e\nInputVariable: x\n  range: 0 1\n  term: A Ramp 0 1 0.5\n", 4, "term height 0.5"),
    ("fll", "Engine: e\nInputVariable: x\n  range: 0 1\n  term: A Triangle 0 1 2\nOutputVariable: y\n  range: 0 1\n"
            "  term: B Triangle 0 1 2\nRuleBlock: r\n  rule: IF x is A then y is B\n", 9, "lower-case 'if'"),
    ("fll", "Engine: e\nInputVariable: x\n  range: 0 1\n  term: A Triangle 0 1 2\nOutputVariable: y\n  range: 0 1\n"
            "  term: B Triangle 0 1 2\nRuleBlock: r\n  rule: if x is A then y is C\n", 9, "no term 'C'"),
    ("fcl", "FUNCTION_BLOCK f\nVAR_INPUT\n x : REAL;\nEND_VAR\nFUZZIFY x\n TERM A := (0, 0) (1, 0.7) (0.5, 0);\n"
            "END_FUZZIFY\nEND_FUNCTION_BLOCK\n", 6, "increasing x"),
    ("fcl", "FUNCTION_BLOCK f\nVAR_INPUT\n x : REAL;\nEND_VAR\nFUZZIFY y\nEND_FUZZIFY\n", 5, "not declared"),
    ("fml", "<fuzzySystem name='a'><knowledgeBase>\n<fuzzyVariable name='x' domainleft='0' domainright='1' type='input'>\n"
            "<fuzzyTerm name='A'><sShape param1='0' param2='1'/></fuzzyTerm></fuzzyVariable></knowledgeBase></fuzzySystem>",
     3, "shape <sShape>"),
    ("fml", "<fuzzySystem>\n<knowledgeBase>\n</fuzzySystem>", 3, "XML syntax error"),
    ("json", '{"name": "a",\n "inputs": [}', 2, "JSON syntax error"),
])
def test_parse_errors_name_source_line(fmt, text, line, what):
    with pytest.raises(ParseError, match=rf"f\.{fmt}:{line}: .*{what}"):
        import_text(text, fmt, f"f.{fmt}")


def test_json_validation_error_names_line():
    text = export(SPECS["fan"], "json").replace('"min"', '"minimum"', 1)
    with pytest.raises(SpecError, match=r"f\.json:\d+: and"):
        import_text(text, "json", "f.json")


def test_fcl_reads_iec_text_with_comments_and_class_forms():
    text = """(* block comment *)
FUNCTION_BLOCK pd
VAR_INPUT
    e : REAL; RANGE := (-1 .. 1);
END_VAR
VAR_OUTPUT
    u : REAL;
END_VAR
FUZZIFY e
    TERM N := TRAPE -1 -1 -0.5 0;   // comment
    TERM P := (0, 0) (0.5, 1) (1, 1);
END_FUZZIFY
DEFUZZIFY u
    TERM Z := TRIAN -0.5 0 0.5;
    METHOD : COG;
    DEFAULT := 0;
    RANGE := (-1 .. 1);
END_DEFUZZIFY
RULEBLOCK No1
    AND : MIN;
    ACT : MIN;
    ACCU : MAX;
    RULE 1 : IF e IS NOT P THEN u IS Z WITH 0.5;
END_RULEBLOCK
END_FUNCTION_BLOCK
"""
    spec = fcl.from_string(text)
    assert spec.inputs[0].terms[0].params == [-1, -1, -0.5, 0]
    assert spec.inputs[0].terms[1].params == [0, 0.5, 1, 1]
    assert spec.rules[0].weight == 0.5


@pytest.mark.parametrize("suffix,text,fmt", [
    (".fis", "", "matlab"), (".fll", "", "fll"), (".fcl", "", "fcl"), (".fml", "", "fml"),
    (".xml", "<?xml version='1.0'?><fuzzySystem/>", "fml"), (".json", "{}", "json"),
    ("", "[System]\nName='x'", "matlab"), ("", "Engine: a\n", "fll"), ("", "FUNCTION_BLOCK a\n", "fcl"),
    (".yaml", "fis:\n  name: a\n", "yaml"), ("", "(0, 0, 1) | (0, 1)", "thesis"), ("", "fis:\n", "yaml"),
    (".fis", "# gfstool-fis\n# name: a\n(0, 0, 1) | (0, 1) [0]", "thesis"), (".fis", "(0, 0, 1)", "thesis"),
    (".fis", "% $Revision: 1.1 $\n[System]", "matlab"), (".txt", "Engine: a", "fll"), (".yml", "", "yaml"),
])
def test_detect(suffix, text, fmt):
    assert detect(text, suffix) == fmt
