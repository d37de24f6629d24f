"""Names as users write them (spaces, quotes, unicode, reserved words, duplicates) survive every format:
import -> export -> import is the identity, and the identifiers are derived the way fuzzylite derives them."""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st

from gfstool.formats import export, import_text, normalize
from gfstool.formats.names import FormatWarning, valid_name
from gfstool.spec.fis import FisSpec
from strategies import fis_specs

ROUND_TRIP = [("matlab", {}), ("fll", {}), ("fcl", {"dialect": "iec"}), ("fcl", {"dialect": "fuzzylite"}),
              ("fml", {}), ("json", {}), ("yaml", {}), ("thesis", {})]

#: words that mean something in some format's grammar or in gfstool's rules
RESERVED = ["none", "any", "not", "if", "then", "and", "or", "is", "with", "very", "TERM", "RANGE", "END_VAR",
            "REAL", "Engine", "rule", "[System]", "NumMFs", "MF1", "%", "#", "-->", "*)", "(*", "//", "'", '"']
names = st.one_of(
    st.text(min_size=1, max_size=12),
    st.sampled_from(RESERVED),
    st.text(alphabet=" -'\"\\:,.()[]{}*/#%;=<>&\n\tÄéü名", min_size=1, max_size=8),
)


def _relabel(spec: FisSpec, labels: list) -> FisSpec:
    """The spec with display labels drawn in order (FIS, then each variable and its terms)."""
    data = spec.model_dump(by_alias=True)
    it = iter(labels)
    data["label"] = next(it)
    for kind in ("inputs", "outputs"):
        for v in data[kind]:
            v["label"] = next(it)
            for t in v["terms"]:
                t["label"] = next(it)
    return FisSpec.model_validate(data)


def _same(back: FisSpec, spec: FisSpec, fmt: str) -> bool:
    """JSON is exact; rule-by-rule formats give ``normalize(spec)``; the YAML writer and the thesis notation
    may write an explicit rule list that is a full grid as the grid, so they are compared normalized."""
    if fmt == "json":
        return back == spec
    if fmt in ("yaml", "thesis"):
        return _canonical(back) == _canonical(spec)
    return back == normalize(spec)


def _canonical(spec: FisSpec) -> dict:
    """The spec with grid cells as term indices (-1 empty) and a rule list that is a grid as the grid."""
    from gfstool.io import fis_from_yaml, fis_to_yaml
    from gfstool.spec.fis import RuleGrid, term_index

    spec = fis_from_yaml(fis_to_yaml(spec), "<canonical>")
    data = spec.model_dump(by_alias=True)
    for v in data["outputs"]:
        v["default"] = next(o for o in spec.outputs if o.name == v["name"]).default_value
    if isinstance(spec.rules, RuleGrid):
        grid = spec.rules.grid if isinstance(spec.rules.grid, dict) else {spec.outputs[0].name: spec.rules.grid}
        outs = {o.name: o for o in spec.outputs}
        data["rules"] = {k: [-1 if c in (-1, "none") else term_index(outs[k], c) for c in cells]
                         for k, cells in grid.items()}
    return data


def _n_names(spec: FisSpec) -> int:
    return 1 + sum(1 + len(v.terms) for v in spec.inputs + spec.outputs)


@st.composite
def labelled_specs(draw):
    spec = draw(fis_specs(n_inputs=(1, 2), n_outputs=(1, 2), n_terms=(1, 3)))
    labels = draw(st.lists(st.one_of(st.none(), names), min_size=_n_names(spec), max_size=_n_names(spec)))
    return _relabel(spec, labels)


@settings(max_examples=120, deadline=None, suppress_health_check=list(HealthCheck))
@given(spec=labelled_specs(), which=st.sampled_from(ROUND_TRIP))
def test_labels_survive_every_format(spec, which):
    fmt, opts = which
    try:
        text = export(spec, fmt, **opts)
    except Exception as exc:  # a format refusing a feature of the random spec (not a name) is fine
        assert type(exc).__name__ == "ExportError" and str(exc).startswith(f"{fmt}:"), exc
        return
    with warnings.catch_warnings():
        warnings.simplefilter("error", FormatWarning)  # a written file must not need disambiguation
        back = import_text(text, fmt)
    assert _same(back, spec, fmt)
    again = import_text(export(back, fmt, **opts), fmt)
    assert again == back


MATLAB = """[System]
Name='{fis}'
Type='mamdani'
Version=2.0
NumInputs=1
NumOutputs=1
NumRules=2
AndMethod='min'
OrMethod='max'
ImpMethod='min'
AggMethod='max'
DefuzzMethod='centroid'

[Input1]
Name='{var}'
Range=[0 1]
NumMFs=2
MF1='{t1}':'trimf',[0 0 1]
MF2='{t2}':'trimf',[0 1 1]

[Output1]
Name='out put'
Range=[0 1]
NumMFs=2
MF1='low':'trimf',[0 0 1]
MF2='high':'trimf',[0 1 1]

[Rules]
1, 1 (1) : 1
2, 2 (1) : 1
"""


@settings(max_examples=60, deadline=None, suppress_health_check=list(HealthCheck))
@given(fis=names, var=names, t1=names, t2=names)
@example(fis="Mamdani-Tip-Calculator", var="sugeno tipper", t1="none", t2="none")
@example(fis="ünïcode", var="1st input", t1="a.b", t2="a_b")
def test_matlab_names_as_written_round_trip(fis, var, t1, t2):
    from gfstool.formats.matlab import writable

    if not all(writable(x) for x in (fis, var, t1, t2)):
        return  # not writable between MATLAB's quotes: nothing a MATLAB file could hold
    text = MATLAB.format(fis=fis, var=var, t1=t1, t2=t2)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", FormatWarning)
        spec = import_text(text, "matlab", "user.fis")
    assert spec.label in (None, fis) and (spec.label or spec.name) == fis
    v = spec.inputs[0]
    assert [(t.label or t.name) for t in v.terms] == [t1, t2]
    assert (v.label or v.name) == var
    for fmt, opts in ROUND_TRIP:
        assert _same(import_text(export(spec, fmt, **opts), fmt), spec, fmt), fmt
    # the names a MATLAB user wrote are written back the same way
    out = export(spec, "matlab")
    assert f"Name='{fis}'" in out and f"MF1='{t1}'" in out and f"MF2='{t2}'" in out


def test_duplicated_term_names_are_kept_with_a_warning():
    text = MATLAB.format(fis="dup", var="x", t1="low", t2="low")
    with pytest.warns(FormatWarning, match="duplicated term name 'low'"):
        spec = import_text(text, "matlab", "dup.fis")
    assert [t.name for t in spec.inputs[0].terms] == ["low", "low_2"]
    assert [t.label for t in spec.inputs[0].terms] == [None, "low"]
    assert spec.rules[1].if_ == {"x": "low_2"}  # rules refer by index in .fis: the second term
    assert "MF2='low'" in export(spec, "matlab")


@pytest.mark.parametrize("text,want", [
    ("Mamdani-Tip-Calculator", "MamdaniTipCalculator"), ("sugeno tipper", "sugenotipper"),
    ("approximation of sin(x)/x", "approximationofsinxx"), ("a.b", "a_b"), ("", "unnamed"), ("  ", "unnamed"),
    ("名前", "unnamed"), ("1st", "_1st"), ("none", "none"),
])
def test_valid_name_is_fuzzylites(text, want):
    """fuzzylite's Op::validName keeps ``_ . [A-Za-z0-9]`` (``unnamed`` for a blank name); gfstool then
    maps ``.`` to ``_`` and prefixes a leading digit (reserved words are suffixed in their scope)."""
    assert valid_name(text) == want


def test_reserved_term_name_none_gets_an_identifier_and_keeps_its_label():
    text = MATLAB.format(fis="f", var="x", t1="none", t2="any")
    spec = import_text(text, "matlab")
    assert [(t.name, t.label) for t in spec.inputs[0].terms] == [("none_", "none"), ("any_", "any")]
    x = np.array([[0.25], [0.75]])
    from gfstool.fis import compile_fis, evaluate

    assert np.all(np.isfinite(evaluate(compile_fis(spec), None, x)))
