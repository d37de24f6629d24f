"""``gfstool eval FIS X1 X2 ...`` / ``--csv POINTS.csv``: evaluate a FIS, print CSV or JSON on stdout."""

from __future__ import annotations

import csv
import io
import json
import sys
from typing import List, Optional

import numpy as np
import typer

from gfstool.cli.common import handle_errors, read_text
from gfstool.errors import SpecError


def read_points(path: str, n_in: int, names: list[str]) -> np.ndarray:
    """Rows of inputs from a CSV file (header optional: a first row that is not all numbers)."""
    reader = csv.reader(io.StringIO(read_text(path)))
    rows = [(reader.line_num, r) for r in reader if any(c.strip() for c in r)]  # (line, cells)
    if not rows:
        raise SpecError(f"{path}: no rows")
    start = 0
    try:
        [float(c) for c in rows[0][1]]
    except ValueError:
        start = 1
        header = [c.strip() for c in rows[0][1]]
        if header != names[: len(header)] or len(header) != n_in:
            raise SpecError(f"{path}:{rows[0][0]}: header {header} does not match the FIS inputs {names}")
    if start == len(rows):
        raise SpecError(f"{path}:{rows[0][0]}: no rows of input values after the header")
    out = []
    for i, r in rows[start:]:
        if len(r) != n_in:
            raise SpecError(f"{path}:{i}: expected {n_in} values (inputs {', '.join(names)}), got {len(r)}")
        try:
            out.append([float(c) for c in r])
        except ValueError:
            raise SpecError(f"{path}:{i}: not a number in {r}") from None
    x = np.array(out, dtype=float)
    bad = np.flatnonzero(~np.isfinite(x).all(axis=1))
    if bad.size:
        raise SpecError(f"{path}:{rows[start + bad[0]][0]}: inputs must be finite numbers, got {out[bad[0]]}")
    return x


def register(app: typer.Typer) -> None:
    @app.command("eval")
    @handle_errors
    def eval_cmd(
        fis: str = typer.Argument(..., help="FIS file (.fis, spec YAML, or an interchange format)."),
        values: Optional[List[str]] = typer.Argument(None, help="One value per input."),
        csv_path: Optional[str] = typer.Option(None, "--csv", help="CSV of input rows (header optional)."),
        as_json: bool = typer.Option(False, "--json", help="Print JSON instead of CSV."),
    ) -> None:
        """Evaluate a FIS at one point or at every row of a CSV file."""
        from gfstool.fis import compile_fis, evaluate_with_info
        from gfstool.io import load_fis

        spec = load_fis(fis).spec
        names = [v.name for v in spec.inputs]
        if csv_path and values:
            raise SpecError("give input values or --csv, not both")
        if csv_path:
            x = read_points(csv_path, len(names), names)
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
        y, no_fire = evaluate_with_info(compile_fis(spec), None, x)
        outs = [v.name for v in spec.outputs]
        if as_json:
            rows = [{**dict(zip(names, map(float, xi))), **dict(zip(outs, map(float, yi)))} for xi, yi in zip(x, y)]
            doc = {"inputs": names, "outputs": outs, "rows": rows, "no_rule_fired": int(no_fire.sum())}
            sys.stdout.write(json.dumps(doc, indent=2) + "\n")
        else:
            w = csv.writer(sys.stdout, lineterminator="\n")
            w.writerow(names + outs)
            for xi, yi in zip(x, y):
                w.writerow([repr(float(v)) for v in xi] + [repr(float(v)) for v in yi])
        if no_fire.any():
            sys.stderr.write(f"note: no rule fired for {int(no_fire.sum())} output value(s); the output default was used\n")
