"""``gfstool eval``: the numba row kernel equals the numpy evaluator; csv / json / npy outputs agree; CSV errors
name the line."""

from __future__ import annotations

import io
import json

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from typer.testing import CliRunner

from gfstool.cli.main import app
from gfstool.fis import compile_fis, evaluate_with_info
from gfstool.fis.rows import evaluate_rows
from strategies import fis_inputs, fis_specs

runner = CliRunner()


@settings(max_examples=40, deadline=None, suppress_health_check=list(HealthCheck))
@given(data=st.data())
def test_row_kernel_equals_the_numpy_evaluator(data):
    spec = data.draw(fis_specs())
    x = data.draw(fis_inputs(spec, n=(1, 12)))
    c = compile_fis(spec)
    y, n_empty = evaluate_rows(c, x)
    want, no_fire = evaluate_with_info(c, None, x)
    np.testing.assert_allclose(y, want, rtol=1e-9, atol=1e-9)
    assert n_empty == int(no_fire.sum())


def test_csv_json_npy_agree_and_keep_the_input_text(repo, tmp_path):
    rng = np.random.default_rng(1)
    x = np.c_[rng.uniform(0, 100, 300), rng.uniform(-1, 1, 300)].tolist()  # Python floats: repr is the number
    pts = tmp_path / "p.csv"
    pts.write_text("x2,v2\n" + "\n".join(f"{a!r}, {b!r}" for a, b in x) + "\n")
    x = np.array(x)
    spec = str(repo / "specs/cart_fis.yaml")
    r = runner.invoke(app, ["eval", spec, "--csv", str(pts)])
    assert r.exit_code == 0, r.output
    lines = r.stdout.splitlines()
    assert lines[0] == "x2,v2,F" and len(lines) == 301 and lines[1].startswith(f"{float(x[0, 0])!r}, {float(x[0, 1])!r},")
    y_csv = np.array([float(ln.rsplit(",", 1)[1]) for ln in lines[1:]])
    r = runner.invoke(app, ["eval", spec, "--csv", str(pts), "--format", "json"])
    doc = json.loads(r.stdout)
    y_json = np.array([row["F"] for row in doc["rows"]])
    out = tmp_path / "y.npy"
    with out.open("wb") as fh:
        import subprocess
        import sys

        p = subprocess.run([sys.executable, "-m", "gfstool", "eval", spec, "--csv", str(pts), "--format", "npy"],
                           stdout=fh, stderr=subprocess.PIPE, cwd=repo)
    assert p.returncode == 0, p.stderr
    arr = np.load(out)
    np.testing.assert_array_equal(arr[:, :2], x)
    want, _ = evaluate_with_info(compile_fis(__import__("gfstool.io", fromlist=["x"]).load_fis(spec).spec), None, x)
    for y in (y_csv, y_json, arr[:, 2]):
        np.testing.assert_allclose(y, want[:, 0], rtol=0, atol=1e-12)
    assert np.array_equal(y_csv, arr[:, 2])  # repr text round trips exactly


@pytest.mark.parametrize("text,message", [
    ("x2,v2\n1,2\n3\n", "p.csv:3: expected 2 values"),
    ("1,2,3\n4\n", "p.csv:1: expected 2 values"),  # the total count matches: each line is checked
    ("1,2\n\n3,4\n5\n", "p.csv:4: expected 2 values"),
    ("1,2\n3,x\n", "p.csv:2: not a number"),
    ("1,2\n3,inf\n", "p.csv:2: inputs must be finite"),
    ("a,b\n1,2\n", "p.csv:1: header ['a', 'b'] does not match"),
    ("x2,v2\n", "no rows after the header"),
])
def test_bad_csv_names_the_line(repo, tmp_path, text, message):
    pts = tmp_path / "p.csv"
    pts.write_text(text)
    r = runner.invoke(app, ["eval", str(repo / "specs/cart_fis.yaml"), "--csv", str(pts)])
    assert r.exit_code != 0 and r.output.startswith("error: ") and message in r.output, r.output


def test_unknown_output_format(repo):
    r = runner.invoke(app, ["eval", str(repo / "specs/fan.yaml"), "50", "--format", "xml"])
    assert r.exit_code != 0 and "expected one of csv, json, npy" in r.output


def test_function_terms_are_evaluated_by_the_numpy_evaluator(tmp_path):
    """The kernel cannot call a formula: ``evaluate_rows`` (and so ``gfstool eval``) uses the numpy evaluator."""
    import yaml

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
    x = np.array([[0.2, 0.1], [-0.7, 0.9], [1.0, -1.0]])
    want, no_fire = evaluate_with_info(compile_fis(FisSpec.model_validate(FIS)), None, x)
    y, n_empty = evaluate_rows(compile_fis(FisSpec.model_validate(FIS)), x)
    assert np.array_equal(y, want) and n_empty == int(no_fire.sum())
    f = tmp_path / "fn.yaml"
    f.write_text(yaml.safe_dump({"fis": FIS}))
    r = runner.invoke(app, ["eval", str(f), "0.2", "0.1"])
    assert r.exit_code == 0, r.output
    assert r.stdout == f"e,d,u\n0.2,0.1,{float(want[0, 0])!r}\n"
