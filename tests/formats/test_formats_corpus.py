"""The corpus under tests/corpus: hand-written files (pdfuzzy from formats-notes, in .fis/.fll/.fcl) and the
bundled examples in every format, with golden grids computed by Octave and the fuzzylite CLI
(``tests/corpus/make_golden.py``).

Golden values are justified three ways: the gfstool column is reproduced by gfstool (1e-12); each tool
column equals that tool's quadrature of gfstool's aggregated output set (Octave: trapz on the same
``resolution`` nodes, 1e-9; fuzzylite: midpoint rule on the FLL resolution, 1e-6 for its 12 printed
decimals and 1e-6 corner tolerance); and re-running the tools reproduces the stored columns.
"""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np
import pytest

from gfstool.fis import compile_fis, evaluate
from gfstool.formats import detect, import_text, normalize
from test_formats_helpers import CORPUS, fuzzylite_cli, octave_evalfis, tool_centroid

FILES = sorted(p for p in CORPUS.iterdir() if p.suffix in (".fis", ".fll", ".fcl", ".fml", ".json"))
GRIDS = sorted(CORPUS.glob("*_grid.csv"))


def _load(path: Path):
    fmt = detect(path.read_text(), path.suffix)
    return import_text(path.read_text(), fmt, str(path))


def _read_grid(path: Path):
    with path.open() as f:
        rows = list(csv.reader(f))
    head, data = rows[0], np.array(rows[1:], dtype=float)
    return head, data


@pytest.mark.parametrize("path", FILES, ids=lambda p: p.name)
def test_corpus_file_imports(path):
    spec = _load(path)
    assert spec.inputs and spec.outputs


def test_pdfuzzy_three_formats_agree_and_match_formats_notes():
    """The three hand-written files differ only where it cannot matter inside the ranges: the .fis writes
    its shoulders with feet outside the range, the FLL has lock-range false and default 0, and only the FLL
    carries a resolution (1000). At a common resolution their outputs inside the ranges are equal."""
    specs = {s: _load(CORPUS / f"pdfuzzy.{s}") for s in ("fis", "fll", "fcl")}
    grid = np.array([[a, b] for a in np.linspace(-0.99, 0.99, 23) for b in np.linspace(-0.99, 0.99, 23)])
    same_res = {s: spec.model_copy(update={"resolution": 1000}) for s, spec in specs.items()}
    ref = evaluate(compile_fis(same_res["fll"]), None, grid)
    for s, spec in same_res.items():
        assert [t.name for v in spec.inputs + spec.outputs for t in v.terms] == ["N", "Z", "P"] * 3 + ["L", "H"]
        np.testing.assert_allclose(evaluate(compile_fis(spec), None, grid), ref, rtol=0, atol=1e-12, err_msg=s)
    x = np.array([[-0.8, -0.8], [0.3, -0.3], [0.0, 0.0]])
    want = np.array([[-0.5, 0.75], [0.0, 0.46622], [0.0, 0.25]])  # formats-notes: Octave, fuzzylite, FLL
    for spec in specs.values():
        np.testing.assert_allclose(evaluate(compile_fis(spec), None, x), want, atol=5e-6)


@pytest.mark.parametrize("name", ["fan", "cart"])
def test_example_corpus_files_are_the_example(name):
    from test_formats_helpers import bundled_examples

    spec = bundled_examples()[name]
    for path in CORPUS.glob(f"{name}.*"):
        if path.suffix in (".fis", ".fll", ".fcl", ".fml"):
            assert _load(path) == normalize(spec), path.name
        elif path.suffix == ".json":
            assert _load(path) == spec


def _grid_case(path: Path):
    name = path.name[: -len("_grid.csv")]
    spec = _load(CORPUS / f"{name}.fis")
    spec_fll = _load(CORPUS / f"{name}.fll")
    head, data = _read_grid(path)
    n_in = len(spec.inputs)
    return name, spec, spec_fll, head, data[:, :n_in], data[:, n_in:]


@pytest.mark.parametrize("path", GRIDS, ids=lambda p: p.name)
def test_golden_grid_justified(path):
    name, spec, spec_fll, head, x, cols = _grid_case(path)
    ours = evaluate(compile_fis(spec), None, x)
    octave_q = tool_centroid(compile_fis(spec), x, "trapz", spec.resolution)
    fl_q = tool_centroid(compile_fis(spec_fll), x, "midpoint", spec_fll.resolution)
    for o in range(len(spec.outputs)):
        np.testing.assert_allclose(cols[:, 3 * o], ours[:, o], rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(cols[:, 3 * o + 1], octave_q[:, o], atol=1e-9)
        np.testing.assert_allclose(cols[:, 3 * o + 2], fl_q[:, o], atol=1e-6)


@pytest.mark.parametrize("path", GRIDS, ids=lambda p: p.name)
def test_golden_grid_reproduced_by_the_tools(path, tmp_path):
    name, spec, spec_fll, head, x, cols = _grid_case(path)
    octave = octave_evalfis(CORPUS / f"{name}.fis", x, spec.resolution, tmp_path)
    fl = fuzzylite_cli(CORPUS / f"{name}.fll", "fll", x, [v.name for v in spec.inputs], tmp_path)
    for o in range(len(spec.outputs)):
        np.testing.assert_allclose(octave[:, o], cols[:, 3 * o + 1], atol=1e-12)
        np.testing.assert_allclose(fl[:, o], cols[:, 3 * o + 2], atol=1e-11)
