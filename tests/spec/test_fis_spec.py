"""FisSpec validation through the YAML loader: every error is a SpecError naming ``file:line`` and the field path."""

from __future__ import annotations

import re
import textwrap

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from gfstool.errors import SpecError
from gfstool.fis import compile_fis
from gfstool.spec.base import validate
from gfstool.spec.fis import FisSpec
from gfstool.spec.yamlload import load_yaml
from strategies import fis_dicts

GOOD = """\
fis:
  name: fan
  inputs:
    - name: temperature
      range: [0, 100]
      terms:
        - {name: Cool, trap: [0, 0, 55, 65]}
        - {name: Warm, tri: [55, 65, 75]}
        - {name: Hot, trap: [65, 75, 100, 100]}
  outputs:
    - name: speed
      range: [0, 1]
      terms:
        - {name: Off, tri: [0, 0, 0.25]}
        - {name: Low, tri: [0, 0.25, 1]}
        - {name: High, tri: [0.25, 1, 1]}
  rules:
    grid: [Off, Low, High]
"""


def _load(tmp_path, text: str) -> FisSpec:
    f = tmp_path / "fis.yaml"
    f.write_text(text)
    data, lines = load_yaml(f)
    return validate(FisSpec, data["fis"], lines, ("fis",))


def _error(tmp_path, text: str) -> str:
    with pytest.raises(SpecError) as exc:
        _load(tmp_path, text)
    return str(exc.value)


def _line_of(text: str, needle: str, nth: int = 0) -> int:
    hits = [i + 1 for i, line in enumerate(text.splitlines()) if needle in line]
    return hits[nth]


def _assert_names(msg: str, tmp_path, line: int, path: str, words: str) -> None:
    assert f"{tmp_path / 'fis.yaml'}:{line}: {path}: " in msg, msg
    assert re.search(words, msg), msg
    assert "@@" not in msg and "[grid]" not in msg and "[list]" not in msg, msg


def test_good_file_loads_and_off_stays_a_string(tmp_path):
    spec = _load(tmp_path, GOOD)
    assert spec.outputs[0].labels == ["Off", "Low", "High"]
    assert spec.rules.grid == ["Off", "Low", "High"]
    assert compile_fis(spec).cons[:, 0].tolist() == [0, 1, 2]


@pytest.mark.parametrize("word", ["Off", "On", "Yes", "No", "off", "y", "n"])
def test_yaml_12_booleans_term_names(tmp_path, word):
    text = GOOD.replace("Off", word)
    spec = _load(tmp_path, text)
    assert spec.outputs[0].terms[0].name == word
    assert spec.rules.grid[0] == word


def test_unsorted_points(tmp_path):
    text = GOOD.replace("{name: Warm, tri: [55, 65, 75]}", "{name: Warm, tri: [65, 55, 75]}")
    msg = _error(tmp_path, text)
    _assert_names(msg, tmp_path, _line_of(text, "Warm"), "fis.inputs[0].terms[1].params", "sorted")


def test_unknown_term_in_grid(tmp_path):
    text = GOOD.replace("grid: [Off, Low, High]", "grid: [Off, Medium, High]")
    msg = _error(tmp_path, text)
    _assert_names(msg, tmp_path, _line_of(text, "grid:"), "fis.rules.grid[1]", "no term 'Medium'")


def test_unknown_term_in_text_rule(tmp_path):
    text = GOOD.replace("    grid: [Off, Low, High]\n", "").replace(
        "  rules:\n", "  rules:\n    - if temperature is Cool then speed is Off\n"
                     "    - if temperature is Tepid then speed is Low\n")
    msg = _error(tmp_path, text)
    _assert_names(msg, tmp_path, _line_of(text, "Tepid"), "fis.rules[1].if.temperature", "no term 'Tepid'")


def test_unknown_term_in_mapping_rule(tmp_path):
    text = GOOD.replace("    grid: [Off, Low, High]\n", "").replace(
        "  rules:\n", "  rules:\n    - if: {temperature: Cool}\n      then: {speed: Fast}\n")
    msg = _error(tmp_path, text)
    _assert_names(msg, tmp_path, _line_of(text, "Fast"), "fis.rules[0].then.speed", "no term 'Fast'")


def test_unreadable_text_rule(tmp_path):
    text = GOOD.replace("    grid: [Off, Low, High]\n", "").replace(
        "  rules:\n", "  rules:\n    - if temperature is Cool then speed is Off\n    - when hot spin fast\n")
    msg = _error(tmp_path, text)
    _assert_names(msg, tmp_path, _line_of(text, "when hot"), "fis.rules[1]", "expected 'if")


def test_text_rule_naming_an_input_twice(tmp_path):
    """'a is L and a is H' used to keep only the last clause silently."""
    text = GOOD.replace("    grid: [Off, Low, High]\n", "").replace(
        "  rules:\n", "  rules:\n    - if temperature is Cool and temperature is Hot then speed is Off\n")
    msg = _error(tmp_path, text)
    _assert_names(msg, tmp_path, _line_of(text, "Cool and"), "fis.rules[0]", "appears twice")


@pytest.mark.parametrize("name", ["any", "None", "NOT"])
def test_reserved_term_names(tmp_path, name):
    """A term named any / none would be read as "input unused" / "empty cell" in rules and grids."""
    text = GOOD.replace("{name: Warm,", f"{{name: {name},")
    msg = _error(tmp_path, text)
    _assert_names(msg, tmp_path, _line_of(text, f"name: {name},"), "fis.inputs[0].terms[1].name", "reserved")


def test_grid_length_wrong(tmp_path):
    text = GOOD.replace("grid: [Off, Low, High]", "grid: [Off, Low]")
    msg = _error(tmp_path, text)
    _assert_names(msg, tmp_path, _line_of(text, "grid:"), "fis.rules.grid", "needs 3 cells")


def test_grid_index_out_of_range(tmp_path):
    text = GOOD.replace("grid: [Off, Low, High]", "grid: [0, 1, 3]")
    msg = _error(tmp_path, text)
    _assert_names(msg, tmp_path, _line_of(text, "grid:"), "fis.rules.grid[2]", "out of range")


@pytest.mark.parametrize("cell", ["true", "1.0"])
def test_grid_bool_or_float_cell_rejected(tmp_path, cell):
    """pydantic's lax int used to read YAML true as 1 and 1.0 as 1 silently."""
    text = GOOD.replace("grid: [Off, Low, High]", f"grid: [Off, {cell}, High]")
    msg = _error(tmp_path, text)
    _assert_names(msg, tmp_path, _line_of(text, "grid:"), "fis.rules.grid[1]", "term name or an integer index")


def test_grid_index_minus_one_is_no_rule(tmp_path):
    spec = _load(tmp_path, GOOD.replace("grid: [Off, Low, High]", "grid: [0, -1, none]"))
    assert compile_fis(spec).cons[:, 0].tolist() == [0, -1, -1]


def test_grid_per_output_mapping_errors_name_the_output(tmp_path):
    text = GOOD.replace("grid: [Off, Low, High]", "grid:\n      speed: [Off, Low, High, Low]")
    msg = _error(tmp_path, text)
    _assert_names(msg, tmp_path, _line_of(text, "speed: [Off"), "fis.rules.grid.speed", "needs 3 cells")


@pytest.mark.parametrize("old,new,path", [
    ("  name: fan\n", "  name: fan\n  colour: red\n", "fis.colour"),
    ("      range: [0, 100]\n", "      range: [0, 100]\n      units: C\n", "fis.inputs[0].units"),
    ("{name: Warm, tri: [55, 65, 75]}", "{name: Warm, tri: [55, 65, 75], hedge: very}", "fis.inputs[0].terms[1].hedge"),
    ("grid: [Off, Low, High]\n", "grid: [Off, Low, High]\n    extra: 1\n", "fis.rules.extra"),
])
def test_unknown_keys(tmp_path, old, new, path):
    text = GOOD.replace(old, new)
    assert text != GOOD
    key = path.rsplit(".", 1)[1]
    msg = _error(tmp_path, text)
    _assert_names(msg, tmp_path, _line_of(text, key + ":"), path, f"unknown key {key!r}")


def test_unknown_operator_value(tmp_path):
    text = GOOD.replace("  name: fan\n", "  name: fan\n  and: minimum\n")
    msg = _error(tmp_path, text)
    _assert_names(msg, tmp_path, _line_of(text, "and: minimum"), "fis.and", "min")


def test_linear_param_count(tmp_path):
    text = textwrap.dedent("""\
    fis:
      type: sugeno
      defuzzification: wtaver
      inputs:
        - {name: a, range: [0, 1], terms: [{name: L, tri: [0, 0, 1]}]}
        - {name: b, range: [0, 1], terms: [{name: L, tri: [0, 0, 1]}]}
      outputs:
        - name: y
          range: [0, 1]
          terms:
            - {name: K, constant: [0.5]}
            - {name: M, linear: [1, 2]}
      rules: ["if a is L then y is M"]
    """)
    msg = _error(tmp_path, text)
    _assert_names(msg, tmp_path, _line_of(text, "linear"), "fis.outputs[0].terms[1].params", "n_inputs \\+ 1 = 3")


@settings(max_examples=60, deadline=None)
@given(data=fis_dicts())
def test_random_valid_dicts_validate_and_compile(data):
    """Every dict the shared strategy draws is a valid spec (the strategy itself is checked here)."""
    spec = FisSpec.model_validate(data)
    c = compile_fis(spec)
    assert c.n_rules >= 1 and c.ante.shape == (c.n_rules, len(spec.inputs))
