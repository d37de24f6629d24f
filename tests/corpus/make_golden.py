"""Regenerate the corpus files of the bundled examples and the golden evaluation grids.

    PYTHONPATH=tests /work/venv/bin/python tests/corpus/make_golden.py

Grids (``<fis>_grid.csv``): a regular grid over the input ranges (interior points: other readers do not
clip). Columns: the inputs, then per output ``<out>.gfstool`` (gfstool.fis.evaluate), ``<out>.octave``
(Octave fuzzy-logic-toolkit ``evalfis(x, readfis(<fis>.fis), resolution)``) and ``<out>.fuzzylite``
(fuzzylite 6 CLI on ``<fis>.fll``). ``tests/formats/test_formats_corpus.py`` checks each tool column against
that tool's quadrature of gfstool's aggregated output set and re-runs the tools.
"""

from __future__ import annotations

import itertools
import tempfile
from pathlib import Path

import numpy as np

from gfstool.fis import compile_fis, evaluate
from gfstool.formats import export, import_text
from test_formats_helpers import bundled_examples, fuzzylite_cli, octave_evalfis

HERE = Path(__file__).resolve().parent
WRITE = [("fis", "matlab", {}), ("fll", "fll", {}), ("fcl", "fcl", {"dialect": "iec"}),
         ("fuzzylite.fcl", "fcl", {"dialect": "fuzzylite"}), ("fml", "fml", {}), ("json", "json", {})]


def grid_points(spec, n: int = 7) -> np.ndarray:
    axes = [np.linspace(v.range[0], v.range[1], n + 2)[1:-1] for v in spec.inputs]
    return np.array(list(itertools.product(*axes)))


def golden(spec, fis_path: Path, fll_path: Path, tmp: Path) -> str:
    x = grid_points(spec)
    ours = evaluate(compile_fis(spec), None, x)
    octave = octave_evalfis(fis_path, x, spec.resolution, tmp)
    fl = fuzzylite_cli(fll_path, "fll", x, [v.name for v in spec.inputs], tmp)
    head = [v.name for v in spec.inputs]
    cols = [x[:, i] for i in range(x.shape[1])]
    for o, v in enumerate(spec.outputs):
        head += [f"{v.name}.gfstool", f"{v.name}.octave", f"{v.name}.fuzzylite"]
        cols += [ours[:, o], octave[:, o], fl[:, o]]
    rows = [",".join(head)] + [",".join(repr(float(c[r])) for c in cols) for r in range(len(x))]
    return "\n".join(rows) + "\n"


def main() -> None:
    specs = bundled_examples()
    specs["pdfuzzy"] = import_text((HERE / "pdfuzzy.fis").read_text(), "matlab", "pdfuzzy.fis")
    with tempfile.TemporaryDirectory() as tmp:
        for name, spec in specs.items():
            if name != "pdfuzzy":
                for suffix, fmt, opts in WRITE:
                    try:
                        (HERE / f"{name}.{suffix}").write_text(export(spec, fmt, **opts))
                    except Exception as exc:  # a documented refusal (e.g. Mamdani wtaver)
                        print(f"{name}.{suffix}: not written: {exc}")
            fis, fll = HERE / f"{name}.fis", HERE / f"{name}.fll"
            if fis.exists() and fll.exists():
                (HERE / f"{name}_grid.csv").write_text(golden(spec, fis, fll, Path(tmp)))


if __name__ == "__main__":
    main()
