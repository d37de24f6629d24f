"""``gfstool eval FIS X1 X2 ...`` / ``--csv POINTS.csv``: evaluate a FIS, print CSV, JSON or .npy on stdout.

The rows go through the numba kernel (``gfstool.fis.rows``: ``fis_eval`` with ``prange`` over chunks); the CSV
is parsed by ``numpy.fromstring`` and written column-wise (outputs as ``repr`` text, the input fields as the file
wrote them), so no Python code runs per row on the csv and npy paths.
"""

from __future__ import annotations

import sys
import warnings
from typing import List, Optional

import numpy as np
import typer

from gfstool.cli.common import handle_errors, read_text
from gfstool.errors import SpecError

FORMATS = ("csv", "json", "npy")


def _is_header(line: str) -> bool:
    try:
        [float(c) for c in line.split(",")]
    except ValueError:
        return True
    return False


def read_points(path: str, n_in: int, names: list[str],
                labels: list[str] | None = None) -> tuple[np.ndarray, list[str]]:
    """Rows of inputs from a CSV file (header optional: a first row that is not all numbers, the inputs'
    identifiers or their display names):
    ``(x (B, n_in), the data lines as written)``. Errors name ``path:line``."""
    text = read_text(path)
    first_end = text.find("\n")
    first = text if first_end < 0 else text[:first_end]
    skip = 0
    if first.strip() and _is_header(first):
        header = [c.strip() for c in first.split(",")]
        if header != names and header != (labels or names):
            raise SpecError(f"{path}:1: header {header} does not match the FIS inputs {names}")
        text, skip = ("" if first_end < 0 else text[first_end + 1:]), 1
    lines = text.splitlines()
    if "" in lines or any(not ln.strip(" \t,") for ln in (lines[:1] + lines[-1:])):  # blank lines: drop them
        numbered = [(i, ln.strip()) for i, ln in enumerate(lines, 1 + skip) if ln.strip(" \t,")]
        lines = [ln for _, ln in numbered]
    else:
        numbered = None
    if not lines:
        raise SpecError(f"{path}: no rows" + (" after the header" if skip else ""))
    body = "\n".join(lines)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)  # fromstring's "could not be read to its end"
        try:
            flat = np.fromstring(body.replace("\n", ","), dtype=float, sep=",")
        except ValueError:  # numpy 2 raises where numpy 1 warned (found by fuzzing): name the bad row
            flat = np.empty(0)
    if flat.size != len(lines) * n_in or not _commas_per_line_are(body, len(lines), n_in - 1):
        _raise_bad_row(path, numbered or list(enumerate(lines, 1 + skip)), n_in, names)
    x = flat.reshape(len(lines), n_in)
    bad = ~np.isfinite(x).all(axis=1)
    if bad.any():
        k = int(np.argmax(bad))
        raise SpecError(f"{path}:{(numbered[k][0] if numbered else k + 1 + skip)}: inputs must be finite numbers")
    return x, lines


def _commas_per_line_are(body: str, n_lines: int, k: int) -> bool:
    """Whether every line of ``body`` has exactly ``k`` commas (vectorized over the bytes)."""
    b = np.frombuffer(body.encode(), dtype=np.uint8)
    ends = np.flatnonzero(b == 10)
    if len(ends) != n_lines - 1:
        return False
    commas = np.flatnonzero(b == 44)
    per_line = np.diff(np.searchsorted(commas, np.concatenate([[-1], ends, [len(b)]])))
    return bool(np.all(per_line == k))


def _raise_bad_row(path: str, numbered: list[tuple[int, str]], n_in: int, names: list[str]) -> None:
    """Find the first bad row (only on the error path) and raise naming its line."""
    for i, ln in numbered:
        cells = ln.split(",")
        if len(cells) != n_in:
            raise SpecError(f"{path}:{i}: expected {n_in} values (inputs {', '.join(names)}), got {len(cells)}")
        try:
            [float(c) for c in cells]
        except ValueError:
            raise SpecError(f"{path}:{i}: not a number in {cells}") from None
    raise SpecError(f"{path}: cannot read the rows as numbers")


def _csv(names: list[str], outs: list[str], lines: list[str], y: np.ndarray) -> str:
    """Header, then each input line as written followed by the outputs' shortest round-trip text."""
    cols = [list(map(repr, y[:, o].tolist())) for o in range(y.shape[1])]
    body = "\n".join(map(",".join, zip(lines, *cols)))
    return ",".join(names + outs) + "\n" + body + ("\n" if lines else "")


def register(app: typer.Typer) -> None:
    @app.command("eval")
    @handle_errors
    def eval_cmd(
        fis: str = typer.Argument(..., help="FIS file (.fis, spec YAML, or an interchange format)."),
        values: Optional[List[str]] = typer.Argument(None, help="One value per input."),
        csv_path: Optional[str] = typer.Option(None, "--csv", help="CSV of input rows (header optional)."),
        out_format: str = typer.Option("csv", "--format", help="csv | json | npy (inputs then outputs, float64)."),
        as_json: bool = typer.Option(False, "--json", help="Same as --format json."),
    ) -> None:
        """Evaluate a FIS at one point or at every row of a CSV file."""
        from gfstool.cli.import_cmd import report_warnings
        from gfstool.io import load_fis

        fmt = "json" if as_json else out_format.lower()
        if fmt not in FORMATS:
            raise SpecError(f"--format {out_format!r}: expected one of {', '.join(FORMATS)}")
        with report_warnings():
            spec = load_fis(fis).spec
        names = [v.name for v in spec.inputs]
        outs = [v.name for v in spec.outputs]
        if csv_path and values:
            raise SpecError("give input values or --csv, not both")
        if csv_path:
            x, lines = read_points(csv_path, len(names), names, [v.label or v.name for v in spec.inputs])
        else:
            if not values or len(values) != len(names):
                raise SpecError(f"{fis}: expected {len(names)} input value(s) ({', '.join(names)}), "
                                f"got {len(values or [])}")
            try:
                x = np.array([[float(v) for v in values]])
            except ValueError:
                raise SpecError(f"input values must be numbers, got {values}") from None
            if not np.all(np.isfinite(x)):
                raise SpecError("input values must be finite numbers")
            lines = [",".join(repr(float(v)) for v in x[0])]
        if fmt == "npy" and sys.stdout.isatty():
            raise SpecError("--format npy writes binary: redirect stdout to a file (… > out.npy)")
        from gfstool.fis import compile_fis
        from gfstool.fis.rows import evaluate_rows

        y, n_empty = evaluate_rows(compile_fis(spec), x)
        if fmt == "json":
            rows = [{**dict(zip(names, xi)), **dict(zip(outs, yi))} for xi, yi in zip(x.tolist(), y.tolist())]
            doc = {"inputs": names, "outputs": outs, "rows": rows, "no_rule_fired": n_empty}
            from gfstool.rundir import json_text

            sys.stdout.write(json_text(doc))
        elif fmt == "npy":
            sys.stdout.flush()
            np.save(sys.stdout.buffer, np.hstack([x, y]))
            sys.stdout.buffer.flush()
        else:
            sys.stdout.write(_csv(names, outs, lines, y))
        if n_empty:
            sys.stderr.write(f"note: no rule fired for {n_empty} output value(s); the output default was used\n")
