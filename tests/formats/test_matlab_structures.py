"""The MATLAB .fis reader on structures real files have (issue 12 item 4), each against a hand computation."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from gfstool.errors import ParseError
from gfstool.fis import compile_fis, evaluate, evaluate_with_info
from gfstool.formats import export, import_text
from gfstool.formats.names import FormatWarning

REAL = """% $Revision: 1.1 $
# a hash comment too
[System]
Name = 'real world-file'
Type = 'sugeno'
Version = 2.0
NumInputs = 3
NumOutputs = 1
NumRules = 4
AndMethod = 'prod'
OrMethod = 'max'
ImpMethod = 'prod'
AggMethod = 'sum'
DefuzzMethod = 'wtaver'
DisableStructuralChecks = 0

[Input1]
Name = 'food quality'
Range = [0 10]
NumMFs = 2
MF1 = 'bad':'trimf',[-10 0 10]
MF2 = 'good':'trimf',[0 10 20]

[Input2]
Name = 'unused'
Range = [0 1]
NumMFs = 0

[Input3]
Name = 'service'
Range = [0 10]
NumMFs = 2
MF1 = 'poor':'trapmf',[-1 0 2 10]
MF2 = 'poor':'trapmf',[0 8 10 11]

[Output1]
Name = 'tip'
Range = [0 0]
NumMFs = 2
MF1 = 'low':'constant',[5]
MF2 = 'high':'linear',[1 0 0 10]

[Rules]
1 0 1, 1 (1) : 1
2 0 -1, 2 (0.5) : 1
1 0 2, 2 (1) : 2
0 0 0, 1 (1) : 1
"""


def _mu_tri(x, a, b, c):
    return max(min((x - a) / (b - a), (c - x) / (c - b)), 0.0)


def _mu_trap(x, a, b, c, d):
    return max(min((x - a) / (b - a), 1.0, (d - x) / (d - c)), 0.0)


def test_a_file_with_every_structure_reads_and_evaluates_as_computed_by_hand():
    with pytest.warns(FormatWarning, match="duplicated term name 'poor'"):
        spec = import_text(REAL, "matlab", "real.fis")
    assert spec.name == "realworldfile" and spec.label == "real world-file"
    assert [v.name for v in spec.inputs] == ["foodquality", "unused", "service"]
    assert spec.inputs[1].terms == [] and spec.outputs[0].range == (0.0, 0.0)
    assert [t.name for t in spec.inputs[2].terms] == ["poor", "poor_2"]
    assert len(spec.rules) == 3  # the all-zero antecedent rule has no effect (MATLAB skips it)
    f, s = 7.0, 3.0
    bad, good = _mu_tri(f, -10, 0, 10), _mu_tri(f, 0, 10, 20)
    poor, poor2 = _mu_trap(s, -1, 0, 2, 10), _mu_trap(s, 0, 8, 10, 11)
    w = [bad * poor, 0.5 * good * (1 - poor), max(bad, poor2)]  # prod AND, NOT, weight, OR (connection 2)
    z = [5.0, f + 10, f + 10]
    want = sum(wi * zi for wi, zi in zip(w, z)) / sum(w)
    y = evaluate(compile_fis(spec), None, np.array([[f, 0.3, s]]))
    assert y[0, 0] == pytest.approx(want, rel=1e-12)
    back = import_text(export(spec, "matlab"), "matlab")
    assert back == spec


def _repeated_mf_file(numbers):
    mfs = "\n".join(f"MF{k}='m{j}':'trimf',[{j - 1} {j} {j + 1}]" for j, k in enumerate(numbers, 1))
    return f"""[System]
Name='rep'
Type='mamdani'
NumInputs=1
NumOutputs=1
NumRules=3

[Input1]
Name='x'
Range=[0 4]
NumMFs=3
{mfs}

[Output1]
Name='y'
Range=[0 4]
NumMFs=3
MF1='a':'trimf',[0 1 2]
MF2='b':'trimf',[1 2 3]
MF3='c':'trimf',[2 3 4]

[Rules]
1, 1 (1) : 1
2, 2 (1) : 1
3, 3 (1) : 1
"""


def test_repeated_mf_numbers_are_read_in_file_order_as_matlab_does():
    """MATLAB's readfis reads the NumMFs lines after NumMFs in order and ignores the number after MF, so
    ``MF1 MF1 MF3`` is MF1, MF2, MF3 as written (Octave refuses such a file: 'next MF expected')."""
    with pytest.warns(FormatWarning, match=r"numbers its MF lines \[1, 1, 3\]; read in file order"):
        spec = import_text(_repeated_mf_file([1, 1, 3]), "matlab", "rep.fis")
    assert [t.params for t in spec.inputs[0].terms] == [[0, 1, 2], [1, 2, 3], [2, 3, 4]]
    with warnings.catch_warnings():
        warnings.simplefilter("error", FormatWarning)
        same = import_text(_repeated_mf_file([1, 2, 3]), "matlab", "ok.fis")
    assert [t.params for t in same.inputs[0].terms] == [t.params for t in spec.inputs[0].terms]


@pytest.mark.parametrize("edit,message", [
    (("Type='mamdani'", "Type='mamdanitype2'"), "rep.fis:3: Type='mamdanitype2': a type-2 Mamdani FIS is not supported"),
    (("Type='mamdani'", "Type='mamdani'\nTypeReductionMethod='karnikmendel'"), "rep.fis:4: TypeReductionMethod=: type-2"),
    (("[0 1 2]\nMF2", "[0 1 2],0.9,0.1\nMF2"), "rep.fis:12: ',0.9,0.1' after the MF parameters: a type-2 MF"),
    (("Type='mamdani'", "Type='tsukamoto'"), "rep.fis:20: outputs[0].terms[0].type: Tsukamoto outputs take "
                                              "monotonic terms"),
    (("Type='mamdani'", "Type='larsen'"), "rep.fis:3: Type='larsen': a Larsen FIS is not supported"),
    (("NumMFs=3\nMF1='m1'", "NumMFs=2\nMF1='m1'"), "rep.fis:14: MF line 3 of [Input1] is beyond NumMFs=2"),
    (("NumRules=3", "NumRules=3\nColour='red'"), "rep.fis:7: unknown [System] key 'Colour'"),
])
def test_unsupported_features_are_refused_in_one_line_naming_line_and_feature(edit, message):
    text = _repeated_mf_file([1, 2, 3]).replace(*edit)
    with pytest.raises(ParseError) as exc:
        import_text(text, "matlab", "rep.fis")
    assert message in str(exc.value) and "\n" not in str(exc.value), str(exc.value)


def test_no_rule_fired_on_the_unused_input_only_file_gives_the_default():
    text = REAL.replace("2 0 -1, 2 (0.5) : 1\n1 0 2, 2 (1) : 2\n0 0 0, 1 (1) : 1\n", "").replace("NumRules = 4",
                                                                                                  "NumRules = 1")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", FormatWarning)
        spec = import_text(text, "matlab")
    y, nf = evaluate_with_info(compile_fis(spec), None, np.array([[10.0, 0.5, 10.0]]))
    assert nf[0, 0] and y[0, 0] == 0.0  # bad(10) = 0: nothing fires; default = mid-range of [0 0]
