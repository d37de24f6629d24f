"""The thesis notation: the fan example, round trips, headers, and parse errors naming the position."""

from __future__ import annotations

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from gfstool.errors import ExportError, ParseError
from gfstool.formats import notation as thesis
from gfstool.io import fis_from_yaml

FAN = "(0, 0, 55, 65) (55, 65, 75) (65, 75, 100, 100) | (0, 0, 0.25) (0, 0.25, 1) (0.25, 1, 1) [0, 1, 2]"


def test_fan_parses_to_the_section_1_3_fis_and_formats_back_exactly():
    spec = thesis.from_string(FAN)
    (temp,), (speed,) = spec.inputs, spec.outputs
    assert [t.type for t in temp.terms] == ["trap", "tri", "trap"]
    assert temp.terms[1].params == [55, 65, 75]
    assert temp.range == (0, 100) and speed.range == (0, 1)
    assert [t.params for t in speed.terms] == [[0, 0, 0.25], [0, 0.25, 1], [0.25, 1, 1]]
    assert spec.rules.grid == {"out1": [0, 1, 2]}
    assert thesis.to_string(spec) == FAN


def test_bundled_fan_spec_exports_the_thesis_string(repo):
    spec = fis_from_yaml((repo / "specs/fan.yaml").read_text(), "fan.yaml")
    assert thesis.to_string(spec) == FAN


def test_cart_string_uses_semicolons_and_row_major_grid(repo):
    spec = fis_from_yaml((repo / "specs/cart_fis.yaml").read_text(), "cart.yaml")
    s = thesis.to_string(spec)
    assert s == ("(0, 0, 49.8, 50.1) (49.8, 50.1, 99.9, 100) (99.9, 100, 100.1) ; "
                 "(-6, -6, -0.2792, 0) (-0.2792, 0, 0.2792) (0, 0.2792, 6, 6) | "
                 "(-2, -1, 0) (-1, 0, 1) (0, 1, 2) [2, 2, 2, 2, 1, 0, 2, 1, 0]")


def test_file_with_header_round_trips_names_ranges_and_operators(repo):
    spec = fis_from_yaml((repo / "specs/cart_fis.yaml").read_text(), "cart.yaml")
    text = thesis.to_file_text(spec, "specs/cart.yaml", {"best_cost": 0.3231})
    back = thesis.from_string(text, "best.fis")
    assert thesis.to_file_text(back, "specs/cart.yaml", {"best_cost": 0.3231}) == text
    assert [v.name for v in back.inputs] == ["x2", "v2"]
    assert back.inputs[0].terms[2].name == "VeryClose"
    assert back.exact_centroid is True and back.outputs[0].default == 0
    assert thesis.read_header(text)["spec"] == "specs/cart.yaml"


@pytest.mark.parametrize("text, where", [
    ("(0, 0, 55 | (0, 1, 2) [0]", "column 11: expected ')', found '|'"),
    ("(0, 1, 2) | (0, 1, 2)", "column 22: expected '[' (the rule base), found end of input"),
    ("(0, 1) | (0, 1, 2) [0]", "column 1: a membership function has 3 (triangle) or 4 (trapezoid) points"),
    ("(2, 1, 0) | (0, 1, 2) [0]", "column 1: membership function points must be sorted"),
    ("(0, 1, 2) | (0, 1, 2) [3]", "rule index 3 out of range"),
    ("(0, 1, 2) (1, 2, 3) | (0, 1, 2) [0]", "rule list needs 2 entries"),
    ("(0, 1, 2) | (0, 1, 2) [0] x", "column 27: unexpected character 'x'"),
    ("(0, 1, 2) | (0, 1, 2) [0.5]", "rule entries are integer MF indices"),
    ("(0, 1, 2) | (0, 1, 2) ; (0, 1, 2) [0]", "expected one rule list per output (2), got 1"),
])
def test_parse_errors_name_the_position(text, where):
    with pytest.raises(ParseError) as exc:
        thesis.from_string(text, "x.fis")
    assert str(exc.value).startswith("x.fis:1: ")
    assert where in str(exc.value)


def test_matlab_files_are_recognised_not_misparsed():
    with pytest.raises(ParseError, match="MATLAB"):
        thesis.from_string("[System]\nName='x'\n", "x.fis")


def test_inexpressible_fis_is_refused_naming_the_feature(repo):
    spec = fis_from_yaml((repo / "specs/fan.yaml").read_text(), "fan.yaml")
    data = spec.model_dump(by_alias=True)
    data["inputs"][0]["terms"][1] = {"name": "Warm", "type": "gauss", "params": [5, 65]}
    from gfstool.spec.fis import FisSpec

    with pytest.raises(ExportError, match="temperature.Warm is gauss"):
        thesis.to_string(FisSpec.model_validate(data))


numbers = st.floats(-1e6, 1e6, allow_nan=False, allow_infinity=False)


@st.composite
def thesis_strings(draw):
    def variable():
        n = draw(st.integers(1, 4))
        mfs = []
        for _ in range(n):
            k = draw(st.sampled_from([3, 4]))
            pts = sorted(draw(st.lists(numbers, min_size=k, max_size=k)))
            if pts[0] == pts[-1]:
                pts[-1] = pts[0] + 1.0
            mfs.append(pts)
        return mfs

    ins = [variable() for _ in range(draw(st.integers(1, 3)))]
    outs = [variable() for _ in range(draw(st.integers(1, 2)))]
    cells = 1
    for v in ins:
        cells *= len(v)
    rules = [[draw(st.integers(-1, len(o) - 1)) for _ in range(cells)] for o in outs]

    def fmt(v):
        return " ".join("(" + ", ".join(thesis.format_number(p) for p in mf) + ")" for mf in v)

    return (" ; ".join(fmt(v) for v in ins) + " | " + " ; ".join(fmt(v) for v in outs) + " "
            + " ".join("[" + ", ".join(map(str, r)) + "]" for r in rules))


@settings(max_examples=150, deadline=None)
@given(thesis_strings())
def test_any_valid_string_round_trips_character_for_character(s):
    spec = thesis.from_string(s)
    assert thesis.to_string(spec) == s
    assert thesis.to_string(thesis.from_string(thesis.to_file_text(spec))) == s


@given(numbers)
def test_number_format_reads_back_exactly(v):
    assert float(thesis.format_number(v)) == v
