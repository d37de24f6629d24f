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
    """Rows of inputs from a CSV file (header optional: a first row that is not all numbers), ``(B, n_in)``.

    Rows are parsed one at a time into a flat float buffer: memory is the text plus 8 bytes per value (a
    list of rows first took 525 MB for a 16 MB file of 10^6 points)."""
    import array
    import math

    reader = csv.reader(io.StringIO(read_text(path)))
    values = array.array("d")
    first_line = None
    for r in reader:
        if not any(c.strip() for c in r):
            continue
        i = reader.line_num
        if first_line is None:
            first_line = i
            try:
                [float(c) for c in r]
            except ValueError:
                header = [c.strip() for c in r]
                if header != names[: len(header)] or len(header) != n_in:
                    raise SpecError(f"{path}:{i}: header {header} does not match the FIS inputs {names}") from None
                continue
        if len(r) != n_in:
            raise SpecError(f"{path}:{i}: expected {n_in} values (inputs {', '.join(names)}), got {len(r)}")
        try:
            row = [float(c) for c in r]
        except ValueError:
            raise SpecError(f"{path}:{i}: not a number in {r}") from None
        if not all(math.isfinite(v) for v in row):
            raise SpecError(f"{path}:{i}: inputs must be finite numbers, got {row}")
        values.extend(row)
    if first_line is None:
        raise SpecError(f"{path}: no rows")
    if not values:
        raise SpecError(f"{path}:{first_line}: no rows of input values after the header")
    return np.frombuffer(values, dtype=float).reshape(-1, n_in).copy()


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
