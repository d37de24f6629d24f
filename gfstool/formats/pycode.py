"""Python code export: one self-contained file (standard library only) with ``evaluate(inputs) -> outputs``.

The file embeds ``gfstool.formats._pyengine`` (an operation-by-operation mirror of
``gfstool.fis.evaluate``: same grid, same exact centroid, same reduction order) and the FIS as a data
literal with every float written exactly (``repr``). Run as a script it reads one input vector per line
(whitespace-separated) from stdin and prints the outputs. Export-only.
"""

from __future__ import annotations

import inspect
import math
import pprint

from gfstool import __version__
from gfstool.errors import ExportError
from gfstool.fis.compiled import compile_fis
from gfstool.formats import _pyengine
from gfstool.formats.names import display
from gfstool.spec.fis import FisSpec

NAME = "python"
SUFFIXES = (".py",)
IMPORTABLE = False
DESCRIPTION = "self-contained Python code, standard library only (export only)"


def fis_data(spec: FisSpec) -> dict:
    """The plain-data tables the embedded engine reads (from the compiled arrays). Raises ExportError for
    what the embedded engines do not implement (``CompiledFis.beyond_classic``)."""
    c = compile_fis(spec)
    beyond = c.beyond_classic()
    if beyond is not None:
        raise ExportError(f"code export: the generated engines implement the classic FIS only, this one uses {beyond}")

    def terms(types, params, start, n):
        return [[(int(types[m]), [float(v) for v in params[m]]) for m in range(int(start[i]), int(start[i + 1]))]
                for i in range(n)]

    return {
        "name": spec.name,
        "inputs": [v.name for v in spec.inputs],
        "outputs": [v.name for v in spec.outputs],
        "n_in": c.n_in, "n_out": c.n_out, "sugeno": bool(c.is_sugeno), "clip": bool(c.clip_inputs),
        "in_range": [[float(a), float(b)] for a, b in c.in_range],
        "out_range": [[float(a), float(b)] for a, b in c.out_range],
        "default": [float(v) for v in c.default],
        "in_terms": terms(c.in_type, c.in_params, c.in_start, c.n_in),
        "out_terms": terms(c.out_type, c.out_params, c.out_start, c.n_out),
        "ante": c.ante.tolist(), "neg": c.neg.tolist(), "conn": c.conn.tolist(),
        "weight": [float(v) for v in c.weight], "cons": c.cons.tolist(),
        "and_op": c.and_op, "or_op": c.or_op, "imp_op": c.imp_op, "agg_op": c.agg_op, "defuzz_op": c.defuzz_op,
        "resolution": c.resolution, "exact": bool(c.exact_centroid and c.exact_ok),
    }


def _check_finite(data: dict) -> None:
    def walk(v):
        if isinstance(v, float) and not math.isfinite(v):
            raise ExportError(f"python: cannot write the non-finite number {v}")
        if isinstance(v, (list, tuple)):
            for w in v:
                walk(w)

    for value in data.values():
        walk(value)


def to_string(spec: FisSpec) -> str:
    """A Python module defining ``evaluate(inputs) -> list[float]`` for ``spec``.

    Names (display names included) appear only as ``repr`` string literals, the docstrings too, so no name
    can end a literal or become code; numbers are written with ``repr`` and must be finite."""
    data = fis_data(spec)
    _check_finite(data)
    engine = inspect.getsource(_pyengine)
    engine = engine.split('"""', 2)[2].lstrip("\n")  # drop the engine's own docstring
    labels_in = [display(v) for v in spec.inputs]
    labels_out = [display(v) for v in spec.outputs]
    doc = (f"FIS {display(spec)!r} exported by gfstool {__version__}: evaluate([{', '.join(map(repr, labels_in))}]) "
           f"-> [{', '.join(map(repr, labels_out))}].\n\n"
           f"Standard library only; outputs equal gfstool.fis.evaluate on the same FIS (same grid of\n"
           f"{data['resolution']} points, same exact centroid, same order of floating-point reductions).\n"
           "Run as a script: one input vector per line on stdin, one output vector per line on stdout.\n")
    return f'''{doc!r}

{engine}

FIS = {pprint.pformat(data, width=110, compact=True, sort_dicts=False)}

INPUTS = {labels_in!r}
OUTPUTS = {labels_out!r}


def evaluate(inputs):
    """Inputs in the order of INPUTS -> outputs in the order of OUTPUTS (floats)."""
    return evaluate_fis(FIS, inputs)


if __name__ == "__main__":
    import sys

    for _line in sys.stdin:
        if _line.strip():
            print(" ".join(repr(v) for v in evaluate([float(t) for t in _line.split()])))
'''


__all__ = ["NAME", "SUFFIXES", "IMPORTABLE", "DESCRIPTION", "to_string", "fis_data"]
