"""`gfstool import`: interchange files to spec YAML that evaluates identically; YAML writing round trips."""

from __future__ import annotations

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from typer.testing import CliRunner

from gfstool.cli.main import app
from gfstool.fis import compile_fis, evaluate
from gfstool.io import fis_from_yaml, fis_to_yaml
from strategies import fis_inputs, fis_specs

runner = CliRunner()


def _same_outputs(a, b, x):
    np.testing.assert_allclose(evaluate(compile_fis(a), None, x), evaluate(compile_fis(b), None, x), rtol=0, atol=1e-12)


def test_a_one_input_or_rule_is_written_as_the_grid_it_is():
    """Found by the property test below: a one-antecedent rule with connective 'or' was written as a rule list,
    read back as 'and' (the connective of one antecedent means nothing) and written the second time as a grid."""
    from gfstool.spec.fis import FisSpec

    spec = FisSpec.model_validate({
        "name": "one", "type": "mamdani",
        "inputs": [{"name": "x0", "range": [0, 0.3], "terms": [{"name": "T0", "tri": [0, 0, 0.003]}]}],
        "outputs": [{"name": "y0", "range": [0, 0.3], "terms": [{"name": "T0", "gauss": [0.009, 0.0]}]},
                    {"name": "y1", "range": [0, 0.3], "terms": [{"name": "T0", "tri": [0, 0, 0.003]}]}],
        "rules": [{"if": {"x0": "T0"}, "then": {"y0": "T0"}, "connective": "or"}]})
    text = fis_to_yaml(spec)
    assert "grid:" in text and fis_to_yaml(fis_from_yaml(text, "<written>")) == text
    _same_outputs(spec, fis_from_yaml(text, "<written>"), np.array([[0.0], [0.001], [0.2]]))


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(data=st.data())
def test_yaml_writer_round_trips_any_fis(data):
    spec = data.draw(fis_specs())
    back = fis_from_yaml(fis_to_yaml(spec), "<written>")
    x = data.draw(fis_inputs(spec, n=6))
    _same_outputs(spec, back, x)
    assert fis_to_yaml(back) == fis_to_yaml(spec)


def test_import_matlab_export_back_to_the_same_grid(repo, tmp_path):
    fis = tmp_path / "cart.fis"
    assert runner.invoke(app, ["export", str(repo / "specs/cart_fis.yaml"), "-f", "matlab", "-o", str(fis)]).exit_code == 0
    out = tmp_path / "cart.yaml"
    r = runner.invoke(app, ["import", str(fis), "-o", str(out)])
    assert r.exit_code == 0, r.output
    text = out.read_text()
    assert "F: [Positive, Positive, Positive, Positive, Zero, Negative, Positive, Zero, Negative]" in text
    orig = fis_from_yaml((repo / "specs/cart_fis.yaml").read_text(), "cart")
    x = np.stack(np.meshgrid(np.linspace(0, 101, 41), np.linspace(-6, 6, 13)), -1).reshape(-1, 2)
    _same_outputs(orig, fis_from_yaml(text, str(out)), x)


def test_import_corpus_fll_and_fcl(repo):
    for name in ("pdfuzzy.fll", "pdfuzzy.fcl", "pdfuzzy.fis"):
        r = runner.invoke(app, ["import", str(repo / "tests/corpus" / name)])
        assert r.exit_code == 0, (name, r.output)
        spec = fis_from_yaml(r.stdout, name)
        assert [v.name for v in spec.outputs] == ["u", "g"]
        y = evaluate(compile_fis(spec), None, np.array([[0.0, 0.0]]))
        assert abs(y[0, 1] - 0.25) < 2e-3  # formats-notes: (0, 0) -> g = 0.25 in every tool


def test_import_errors_are_one_line(repo, tmp_path):
    bad = tmp_path / "x.fll"
    bad.write_text("Engine: x\nInputVariable: a\n  term: A Triangle 0 1\n")
    r = runner.invoke(app, ["import", str(bad)])
    assert r.exit_code != 0 and r.output.startswith("error: ") and "Traceback" not in r.output
    r = runner.invoke(app, ["import", str(repo / "specs/fan.yaml"), "-f", "nosuch"])
    assert r.exit_code != 0 and "expected one of" in r.output
