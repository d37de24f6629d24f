"""Spec errors in gfstool's words (issue 16 items 3 and 4): a misspelled key or value names the closest valid
one, never pydantic's wording; a ``--set`` names itself, and one that adds a key to a free-form mapping such
as ``plant.params`` is an error naming the closest existing key."""

from __future__ import annotations

import pytest
from typer.testing import CliRunner

from gfstool.cli.main import app
from gfstool.errors import SpecError
from gfstool.experiment import load_experiment
from gfstool.spec.fis import SHAPES
from gfstool.spec.wording import closest

runner = CliRunner()
PYDANTIC = ("Extra inputs are not permitted", "Input should be", "Field required", "Input tag")


def _error(tmp_path, repo, name, old, new):
    text = (repo / name).read_text()
    assert old in text
    path = tmp_path / "spec.yaml"
    path.write_text(text.replace(old, new, 1))
    r = runner.invoke(app, ["validate", str(path)])
    assert r.exit_code == 2, r.output
    line = next(i + 1 for i, t in enumerate(path.read_text().splitlines()) if new.strip().split("\n")[-1] in t)
    return r.output, f"{path}:{line}"


@pytest.mark.parametrize("name, old, new, words", [
    ("specs/fan.yaml", "  name: fan\n", "  name: fan\n  defuzzfication: centroid\n",
     "fis.defuzzfication: unknown key 'defuzzfication' (did you mean 'defuzzification'?)"),
    ("specs/fan.yaml", "{name: Warm, tri: [55, 65, 75]}", "{name: Warm, type: trinagle, params: [55, 65, 75]}",
     "fis.inputs[0].terms[1].type: unknown value 'trinagle' (did you mean 'tri'?); expected 'tri', 'trap'"),
    ("specs/fan.yaml", "{name: Warm, tri: [55, 65, 75]}", "{name: Warm, trinagle: [55, 65, 75]}",
     "fis.inputs[0].terms[1].trinagle: unknown key 'trinagle' (did you mean 'tri'?)"),
    ("specs/fan.yaml", "grid: [Off, Low, High]", "grid: [Off, Lwo, High]",
     "fis.rules.grid[1]: speed has no term 'Lwo' (did you mean 'Low'?)"),
    ("specs/fan.yaml", "  name: fan\n", "  name: fan\n  and: minimum\n",
     "fis.and: unknown value 'minimum' (did you mean 'min'?)"),
    ("specs/cart.yaml", "method: dop853 ", "method: dop85 ",
     "sim.method: unknown value 'dop85' (did you mean 'dop853'?); expected 'dop853', 'rk45', 'rk4', 'euler', "
     "'zoh' or 'exact'"),
    ("specs/cart.yaml", "  rtol: 1.0e-10\n", "  rtool: 1.0e-10\n", "sim.rtool: unknown key 'rtool' (did you mean 'rtol'?)"),
    ("specs/cart.yaml", "plant:\n  type: ode\n", "plant:\n  type: oed\n", "plant.type: unknown type 'oed' (did you mean 'ode'?)"),
])
def test_file_errors_name_line_path_and_closest_name(tmp_path, repo, name, old, new, words):
    out, where = _error(tmp_path, repo, name, old, new)
    assert out.startswith(f"error: {where}: "), out
    assert words in out, out
    assert not any(p in out for p in PYDANTIC), out
    assert "Traceback" not in out


@pytest.mark.parametrize("rule, words", [
    ("if temperature is Coool then speed is Low", "temperature has no term 'Coool' (did you mean 'Cool'?)"),
    ("if temprature is Hot then speed is High", "unknown input 'temprature' (did you mean 'temperature'?)"),
    ("if temperature is Hot then sped is High", "unknown output 'sped' (did you mean 'speed'?)"),
])
def test_rule_term_and_variable_names_get_suggestions(tmp_path, repo, rule, words):
    out, where = _error(tmp_path, repo, "specs/fan.yaml", "rules:\n    grid: [Off, Low, High]",
                        f'rules:\n    - "{rule}"')
    assert out.startswith(f"error: {where}: fis.rules[0]."), out
    assert words in out, out


@pytest.mark.parametrize("spec, item, words", [
    ("examples/dc_motor.yaml", "plant.params.T_lod=0.02",
     "--set plant.params.T_lod=0.02: unknown key 'T_lod' (did you mean plant.params.T_load?)"),
    ("specs/cart.yaml", "plant.params.m22=3", "--set plant.params.m22=3: unknown key 'm22' (did you mean plant.params.m2?)"),
    ("specs/cart.yaml", "plant.parms.m2=3", "--set plant.parms.m2=3: plant.parms: unknown key 'parms' (did you mean plant.params?)"),
    ("specs/cart.yaml", "sim.methd=rk4", "--set sim.methd=rk4: sim.methd: unknown key 'methd' (did you mean sim.method?)"),
    ("specs/cart.yaml", "sim.method=rk5", "--set sim.method=rk5: sim.method: unknown value 'rk5' (did you mean 'rk45'?)"),
    ("specs/cart.yaml", "fis.inputs.0.range=[1, 0]", "--set fis.inputs.0.range=[1, 0]: fis.inputs[0].range: range must be"),
    ("specs/cart.yaml", "fis.inputs.5.range=[0, 1]", "--set fis.inputs.5.range=[0, 1]: fis.inputs is a list of 2: no item 5"),
])
def test_set_errors_name_the_set_item(repo, spec, item, words):
    with pytest.raises(SpecError) as ei:
        load_experiment(str(repo / spec), [item]).load_case()
    msg = str(ei.value)
    assert msg.startswith(f"--set {item}: "), msg
    assert words in msg, msg
    assert not any(p in msg for p in PYDANTIC), msg


def test_set_error_through_the_cli_exits_2_without_simulating(repo):
    r = runner.invoke(app, ["simulate", str(repo / "examples/dc_motor.yaml"), "--set", "plant.params.T_lod=0.02"])
    assert r.exit_code == 2
    assert r.output == "error: --set plant.params.T_lod=0.02: unknown key 'T_lod' (did you mean plant.params.T_load?)\n"


@pytest.mark.parametrize("item", [
    "plant.params.T_load=0.02",          # an existing key of a free-form mapping
    "cost.terms.ise=1",                  # a new key of a mapping whose keys the model checks (metric names)
    "scenarios.heavy.params.R=2",        # a new plant param override of a scenario (checked against the plant)
    "sim.dt=0.0002",                     # a model field
])
def test_valid_set_items_are_accepted(repo, item):
    exp = load_experiment(str(repo / "examples/dc_motor.yaml"), [item])
    exp.load_case()


def test_a_set_key_the_model_checks_keeps_the_models_message(repo):
    with pytest.raises(SpecError, match=r"^--set scenarios.heavy.params.JJ=1: .*unknown plant param 'JJ'"):
        load_experiment(str(repo / "examples/dc_motor.yaml"), ["scenarios.heavy.params.JJ=1"]).load_case()


def test_closest_names():
    assert closest("trinagle", SHAPES) == "tri"
    assert closest("gaussian", SHAPES) == "gauss"
    assert closest("trapezoid", SHAPES) == "trap"
    assert closest("CENTROID", ["centroid", "bisector"]) == "centroid"
    assert closest("qqq", SHAPES) is None
