"""Generated code is injection-proof: random display names (quotes, backslashes, ``*/``, newlines, unicode,
code) exported to C and Python give code that compiles (gcc -std=c99 -Wall -Wextra -Werror -pedantic;
``python -I``), evaluates to gfstool's outputs, and never runs a name."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st

from gfstool.errors import ExportError
from gfstool.fis import compile_fis, evaluate
from gfstool.formats import export
from gfstool.spec.fis import FisSpec
from strategies import fis_inputs, fis_specs
from test_formats_helpers import run_c

SENTINEL = "gfstool_injection_sentinel"
ATTACKS = [
    '*/ int pwned = 1; /*', '"""; import os; os.system("touch %s") #' % SENTINEL,
    "'''; __import__('os').system('touch %s') #" % SENTINEL, "\\\n#include <stdio.h>\n", "??/\nint x;",
    "\\N{BULLET}", "\\u0041", "\x00", "\r\n", "\u2028", "${x}", "{spec}", "%s%d", "</script>", "-->",
]
names = st.one_of(st.sampled_from(ATTACKS), st.text(min_size=1, max_size=10),
                  st.text(alphabet="'\"\\*/\n\t?#%{}$`;", min_size=1, max_size=8))


def _labelled(spec: FisSpec, labels: list) -> FisSpec:
    data = spec.model_dump(by_alias=True)
    it = iter(labels)
    data["label"] = next(it)
    for kind in ("inputs", "outputs"):
        for v in data[kind]:
            v["label"] = next(it)
            for t in v["terms"]:
                t["label"] = next(it)
    return FisSpec.model_validate(data)


@st.composite
def attacked_specs(draw):
    spec = draw(fis_specs(n_inputs=(1, 2), n_outputs=(1, 2), n_terms=(1, 3)))
    n = 1 + sum(1 + len(v.terms) for v in spec.inputs + spec.outputs)
    return _labelled(spec, draw(st.lists(names, min_size=n, max_size=n)))


def _check_no_sentinel(where: Path) -> None:
    assert not list(where.rglob(SENTINEL)) and not Path(SENTINEL).exists(), "a name was executed"


@settings(max_examples=15, deadline=None, suppress_health_check=list(HealthCheck))
@given(spec=attacked_specs(), data=st.data())
def test_python_export_with_hostile_names(spec, data, tmp_path_factory):
    tmp = tmp_path_factory.mktemp("py")
    try:
        code = export(spec, "python")
    except ExportError:
        return
    path = tmp / "fis_export.py"
    path.write_text(code, encoding="utf-8")
    x = data.draw(fis_inputs(spec, n=(1, 5)))
    text = "\n".join(" ".join(repr(float(v)) for v in row) for row in x) + "\n"
    r = subprocess.run([sys.executable, "-I", str(path)], input=text, capture_output=True, text=True, cwd=tmp,
                       timeout=60)
    assert r.returncode == 0, r.stderr
    got = np.array([[float(v) for v in ln.split()] for ln in r.stdout.splitlines()])
    np.testing.assert_allclose(got, evaluate(compile_fis(spec), None, x), rtol=0, atol=1e-12)
    _check_no_sentinel(tmp)
    # the names are data: the module's INPUTS are the display names, exactly
    ns: dict = {}
    exec(compile(code, str(path), "exec"), ns)  # noqa: S102 - the point of the test: importing runs no name
    assert ns["INPUTS"] == [v.label or v.name for v in spec.inputs]
    _check_no_sentinel(tmp)


@settings(max_examples=8, deadline=None, suppress_health_check=list(HealthCheck))
@given(spec=attacked_specs(), data=st.data())
@example(spec=None, data=None)
def test_c_export_with_hostile_names(spec, data, tmp_path_factory):
    if spec is None:  # the explicit example: every attack string at once on a fixed FIS
        from gfstool.io import load_fis

        base = load_fis(Path(__file__).resolve().parents[2] / "specs" / "cart_fis.yaml").spec
        n = 1 + sum(1 + len(v.terms) for v in base.inputs + base.outputs)
        spec = _labelled(base, (ATTACKS * n)[:n])
        x = np.array([[10.0, 0.5], [90.0, -0.5], [50.0, 0.0]])
    else:
        x = data.draw(fis_inputs(spec, n=(1, 5)))
    tmp = tmp_path_factory.mktemp("c")
    try:
        code = export(spec, "c")
    except ExportError:
        return
    header = code[:code.index("*/") + 2]  # the comment with the names ends where the first "*/" is
    assert header.count("/*") == 1 and "??" not in header and "\\\n" not in header
    assert code[len(header):].lstrip().startswith("#include <math.h>")
    got = run_c(code, spec.name, len(spec.inputs), len(spec.outputs), x, tmp)
    np.testing.assert_allclose(got, evaluate(compile_fis(spec), None, x), rtol=0, atol=1e-12)
    _check_no_sentinel(tmp)


@pytest.mark.parametrize("fmt", ["c", "python"])
def test_non_finite_numbers_are_refused(repo, fmt):
    from gfstool.io import load_fis

    spec = load_fis(repo / "specs" / "fan.yaml").spec
    data = spec.model_dump(by_alias=True)
    data["outputs"][0]["default"] = float("inf")
    with pytest.raises(ValueError, match="default must be a finite number"):
        FisSpec.model_validate(data)  # the spec refuses it; the exporter still guards a spec built in code
    bad = spec.model_copy(update={"outputs": [spec.outputs[0].model_copy(update={"default": float("inf")})]})
    with pytest.raises(ExportError, match="non-finite"):
        export(bad, fmt)
