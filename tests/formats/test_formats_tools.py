"""Exported files checked by the real tools: pyfuzzylite (FLL), the fuzzylite 6 CLI (.fis, FCL fuzzylite
dialect, FLL), Octave + fuzzy-logic-toolkit (.fis), gcc (C export), ``python -I`` (Python export).

A missing tool FAILS the test with the package to install. Tolerances are explained in
``test_formats_helpers``: a tool must equal its own quadrature of gfstool's aggregated output set to
rounding; Sugeno systems (no integration) must equal gfstool to rounding.
"""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from gfstool.fis import compile_fis, evaluate
from gfstool.formats._common import flat_rules
from gfstool.formats import ccode, fcl, fll, matlab, pycode  # noqa: F401
from strategies import fis_inputs, fis_specs
from test_fis_exact import TINY_CASES, tiny_activation_spec
from test_formats_helpers import (bundled_examples, export_or_refusal, fuzzylite_cli, inside_points, octave_evalfis, require, run_c,
                                  tool_centroid)

SPECS = bundled_examples()
def _settings(n: int) -> settings:
    return settings(max_examples=n, deadline=None, suppress_health_check=list(HealthCheck), derandomize=True)


def _pyfuzzylite_eval(text: str, x: np.ndarray) -> np.ndarray:
    import fuzzylite as fl

    engine = fl.FllImporter().from_string(text)
    for i, v in enumerate(engine.input_variables):
        v.value = np.asarray(x[:, i], float)
    engine.process()
    return np.column_stack([np.broadcast_to(np.asarray(v.value, float), (len(x),)) for v in engine.output_variables])


def _check_against_quadrature(spec, x, got, rule, n, tol, empty_nan=False):
    c = compile_fis(spec)
    ours = evaluate(c, None, x)
    if spec.type == "sugeno":
        np.testing.assert_allclose(got, ours, rtol=1e-9, atol=1e-9)
        return
    want = tool_centroid(c, x, rule, n, empty_nan)
    np.testing.assert_allclose(got, want, rtol=0, atol=tol, equal_nan=True)
    # so the whole tool-vs-gfstool difference is the quadrature difference |want - ours|, O((hi - lo) / n)
    fired = ~np.isnan(want)
    assert np.all((np.abs(got - ours) <= np.abs(want - ours) + tol)[fired])


@pytest.mark.peers
@pytest.mark.parametrize("name", sorted(SPECS))
def test_pyfuzzylite_reads_fll_of_examples(name):
    spec = SPECS[name]
    text = export_or_refusal(spec, "fll")
    if text is None:
        return
    x = inside_points(spec, 300)
    got = _pyfuzzylite_eval(text, x)
    _check_against_quadrature(spec, x, got, "midpoint", spec.resolution, 1e-9)


@pytest.mark.peers
def test_pyfuzzylite_fan_matches_within_grid_step():
    """The plain tool-vs-gfstool difference for the fan is below one grid step of the coarser grid."""
    spec = SPECS["fan"]
    x = np.linspace(0, 100, 201)[:, None]
    got = _pyfuzzylite_eval(fll.to_string(spec), x)
    ours = evaluate(compile_fis(spec), None, x)
    assert np.max(np.abs(got - ours)) <= 1.0 / (spec.resolution - 1)


@pytest.mark.peers
@_settings(60)
@given(data=st.data())
def test_pyfuzzylite_random_fis(data):
    spec = data.draw(fis_specs(defuzzification=None, n_terms=(1, 4)))
    assume(not (spec.type == "mamdani" and spec.defuzzification != "centroid"))
    x = data.draw(fis_inputs(spec, n=(1, 6)))
    got = _pyfuzzylite_eval(fll.to_string(spec), x)
    _check_against_quadrature(spec, x, got, "midpoint", spec.resolution, 1e-9)


@pytest.mark.parametrize("name", sorted(SPECS))
@pytest.mark.parametrize("fmt", ["fis", "fcl", "fll"])
def test_fuzzylite_cli_imports_and_evaluates(name, fmt, tmp_path):
    spec = SPECS[name]
    text = export_or_refusal(spec, {"fis": "matlab"}.get(fmt, fmt), **({"dialect": "fuzzylite"} if fmt == "fcl" else {}))
    if text is None:
        return
    path = tmp_path / f"{name}.{fmt}"
    path.write_text(text)
    x = inside_points(spec, 60)
    got = fuzzylite_cli(path, fmt, x, [v.name for v in spec.inputs], tmp_path)
    # .fis and FCL carry no resolution: fuzzylite uses its default Centroid resolution of 100
    n = spec.resolution if fmt == "fll" else 100
    _check_against_quadrature(spec, x, got, "midpoint", n, 1e-6, empty_nan=fmt == "fis")


def test_fuzzylite_cli_rejects_iec_dialect_rules_silently(tmp_path):
    """Why the fuzzylite dialect exists: the IEC file loads in fuzzylite but its upper-case rules are
    dropped (every output = DEFAULT), as formats-notes reports."""
    spec = SPECS["fan"]
    path = tmp_path / "fan.fcl"
    path.write_text(fcl.to_string(spec, dialect="iec").replace("    ACCU : MAX;\n", "").replace(
        "    temperature : REAL; RANGE := (0 .. 100);", "    temperature : REAL;"))
    x = np.array([[10.0], [90.0]])
    got = fuzzylite_cli(path, "fcl", x, ["temperature"], tmp_path)
    assert np.allclose(got, spec.outputs[0].default_value) or np.all(np.isnan(got))


@_settings(8)
@given(data=st.data())
def test_fuzzylite_cli_random_fis(data, tmp_path_factory):
    spec = data.draw(fis_specs(kind="mamdani", defuzzification="centroid", input_shapes=("tri", "trap"),
                               output_shapes=("tri", "trap"), aggregation=("max", "probor"), n_inputs=(1, 2)))
    tmp = tmp_path_factory.mktemp("fl")
    x = inside_points(spec, 20, seed=1)
    for fmt, text in (("fll", fll.to_string(spec)), ("fis", matlab.to_string(spec))):
        path = tmp / f"r.{fmt}"
        path.write_text(text)
        got = fuzzylite_cli(path, fmt, x, [v.name for v in spec.inputs], tmp)
        _check_against_quadrature(spec, x, got, "midpoint", spec.resolution if fmt == "fll" else 100, 1e-6,
                                  empty_nan=fmt == "fis")


@pytest.mark.parametrize("name", sorted(SPECS))
def test_octave_readfis_evalfis(name, tmp_path):
    spec = SPECS[name]
    text = export_or_refusal(spec, "matlab")
    if text is None:
        return
    path = tmp_path / f"{name}.fis"
    path.write_text(text)
    x = inside_points(spec, 40)
    got = octave_evalfis(path, x, spec.resolution, tmp_path)
    _check_against_quadrature(spec, x, got, "trapz", spec.resolution, 1e-9)


@_settings(6)
@given(data=st.data())
def test_octave_random_fis(data, tmp_path_factory):
    """Octave's toolkit has no probor and demands A < B <= C < D; everything else as gfstool. Its
    ``aggregate_output_mamdani`` applies ``max`` to a 1 x N row when a FIS has a single rule, which turns
    the output set into a constant (a toolkit 0.4.6 bug, seen here), so at least two rules are drawn."""
    spec = data.draw(fis_specs(kind="mamdani", defuzzification="centroid", or_="max", aggregation=("max", "sum"),
                               input_shapes=("tri", "trap", "gauss"), output_shapes=("tri", "trap", "gauss"),
                               clip_inputs=True, n_inputs=(1, 2)))
    for v in spec.outputs:  # keep output sets resolvable on the grid (no set narrower than two steps)
        step = (v.range[1] - v.range[0]) / (spec.resolution - 1)
        assume(all((t.params[-1] - t.params[0] if t.type != "gauss" else t.params[0]) >= 2 * step for t in v.terms))
    assume(len(flat_rules(spec)) >= 2)
    text = matlab.to_string(spec)
    for line in text.splitlines():
        if "trimf" in line or "trapmf" in line:
            p = [float(v) for v in line.split("[")[1].rstrip("]").split()]
            assume(p[0] < p[1] and p[-2] < p[-1])
    tmp = tmp_path_factory.mktemp("oct")
    path = tmp / "r.fis"
    path.write_text(text)
    x = inside_points(spec, 15, seed=2)
    got = octave_evalfis(path, x, spec.resolution, tmp)
    _check_against_quadrature(spec, x, got, "trapz", spec.resolution, 1e-9)


@pytest.mark.parametrize("name", sorted(SPECS))
def test_c_export_compiles_and_matches(name, tmp_path):
    spec = SPECS[name]
    rng = np.random.default_rng(3)
    lo = np.array([v.range[0] for v in spec.inputs])
    hi = np.array([v.range[1] for v in spec.inputs])
    x = lo + (hi - lo) * rng.uniform(-0.2, 1.2, (400, len(lo)))
    got = run_c(ccode.to_string(spec), spec.name, len(spec.inputs), len(spec.outputs), x, tmp_path)
    np.testing.assert_allclose(got, evaluate(compile_fis(spec), None, x), rtol=1e-12, atol=1e-12)


@_settings(40)
@given(data=st.data())
def test_c_export_random_fis(data, tmp_path_factory):
    spec = data.draw(fis_specs())
    x = data.draw(fis_inputs(spec, n=(1, 8)))
    got = run_c(ccode.to_string(spec, name="rnd"), "rnd", len(spec.inputs), len(spec.outputs), x,
                tmp_path_factory.mktemp("c"))
    want = evaluate(compile_fis(spec), None, x)
    scale = max(1.0, float(np.max(np.abs(want))))
    np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-12 * scale)


def _run_python_isolated(source: str, x: np.ndarray, tmp: Path) -> np.ndarray:
    path = tmp / "fis_export.py"
    path.write_text(source)
    text = "\n".join(" ".join(repr(float(v)) for v in row) for row in x) + "\n"
    r = subprocess.run([sys.executable, "-I", str(path)], input=text, capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    return np.array([[float(v) for v in ln.split()] for ln in r.stdout.splitlines()]).reshape(len(x), -1)


@pytest.mark.parametrize("name", sorted(SPECS))
def test_python_export_runs_isolated_and_matches(name, tmp_path):
    spec = SPECS[name]
    src = pycode.to_string(spec)
    imported = set(re.findall(r"^\s*(?:import|from)\s+(\w+)", src, re.M))
    assert imported <= {"math", "sys"}, imported
    x = inside_points(spec, 200) * 1.1
    got = _run_python_isolated(src, x, tmp_path)
    np.testing.assert_allclose(got, evaluate(compile_fis(spec), None, x), rtol=1e-12, atol=1e-12)


@_settings(80)
@given(data=st.data())
def test_python_export_random_fis(data):
    spec = data.draw(fis_specs())
    x = data.draw(fis_inputs(spec, n=(1, 6)))
    ns: dict = {}
    exec(compile(pycode.to_string(spec), "<export>", "exec"), ns)  # noqa: S102 - our own generated code
    got = np.array([ns["evaluate"](list(row)) for row in x])
    want = evaluate(compile_fis(spec), None, x)
    scale = max(1.0, float(np.max(np.abs(want))))
    np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-12 * scale)


def test_require_names_the_package():
    with pytest.raises(AssertionError, match="apt-get install -y no-such-package"):
        require("no-such-tool-gfstool", "no-such-package")


@pytest.mark.parametrize("implication, limit", TINY_CASES)
def test_exports_exact_centroid_of_tiny_activations(implication, limit, tmp_path):
    """The exported C and Python engines scale subnormal activations as the evaluator does (the case of
    tests/fis/test_fis_exact.py::test_exact_centroid_of_tiny_activations)."""
    spec = tiny_activation_spec(implication)
    x = np.array([[1e-316], [5e-324], [0.5]])
    want = evaluate(compile_fis(spec), None, x)
    assert abs(want[0, 0] - limit) <= 32 * 2.0 ** -53 * limit
    got_c = run_c(ccode.to_string(spec), spec.name, 1, 1, x, tmp_path)
    ns: dict = {}
    exec(compile(pycode.to_string(spec), "<export>", "exec"), ns)  # noqa: S102 - our own generated code
    got_py = np.array([ns["evaluate"](list(row)) for row in x])
    np.testing.assert_allclose(got_c, want, rtol=1e-12, atol=0)
    np.testing.assert_allclose(got_py, want, rtol=1e-12, atol=0)
