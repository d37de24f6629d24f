"""``gfstool eval FIS X1 X2 ...`` / ``--csv POINTS.csv``: evaluate a FIS, print CSV, JSON or .npy on stdout.

The rows go through the numba kernel (``gfstool.fis.rows``: ``fis_eval`` with ``prange`` over chunks); the CSV
is read and the csv / json text written by numba passes over bytes (``gfstool.formats.points``: exact float
parsing, outputs as Python's ``repr`` text, the input fields as the file wrote them), so no Python code runs per
row (except for json with a non-finite output, which takes ``json_text``'s rule).
"""

from __future__ import annotations

import sys
from typing import TYPE_CHECKING, List, Optional

import typer

from gfstool.cli.common import console, handle_errors, point_values
from gfstool.errors import SpecError

if TYPE_CHECKING:
    import numpy as np

    from gfstool.formats.points import Points

FORMATS = ("csv", "json", "npy")


def read_points(path: str, n_in: int, names: list[str],
                labels: list[str] | None = None) -> tuple[np.ndarray, Points]:
    """Rows of inputs from a CSV file (``gfstool.formats.points``): ``(x (B, n_in), the rows with their text)``.
    Errors name ``path:line`` (and a bad cell's column)."""
    from gfstool.formats import points

    pts = points.read_points(path, n_in, names, labels)
    return pts.x, pts


def write_output(fmt: str, names: list[str], outs: list[str], pts: Points, y: np.ndarray, n_empty: int) -> None:
    """Print the rows with their outputs on stdout as ``fmt`` (csv, json or npy), in one write."""
    import numpy as np

    from gfstool.formats import points

    sys.stdout.flush()
    if fmt == "npy":
        np.save(sys.stdout.buffer, np.hstack([pts.x, y]))
    elif fmt == "json":
        sys.stdout.buffer.write(points.json_bytes(names, outs, pts.x, y, n_empty))
    else:
        sys.stdout.buffer.write(points.csv_bytes(names, outs, pts, y))
    sys.stdout.buffer.flush()


def register(app: typer.Typer) -> None:
    @app.command("eval", context_settings={"ignore_unknown_options": True})  # negative values: eval FIS -0.2
    @handle_errors
    def eval_cmd(
        ctx: typer.Context,
        fis: str = typer.Argument(..., help="FIS file (.fis, spec YAML, or an interchange format)."),
        values: Optional[List[str]] = typer.Argument(None, help="One value per input."),
        csv_path: Optional[str] = typer.Option(None, "--csv", help="CSV of input rows (header optional)."),
        out_format: str = typer.Option("csv", "--format", help="csv | json | npy (inputs then outputs, float64)."),
        as_json: bool = typer.Option(False, "--json", help="Same as --format json."),
    ) -> None:
        """Evaluate a FIS at one point or at every row of a CSV file."""
        import numpy as np

        from gfstool.cli.render import report_warnings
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
            _, pts = read_points(csv_path, len(names), names, [v.label or v.name for v in spec.inputs])
        else:
            x = np.array([point_values(ctx, fis, values, names)])
            from gfstool.formats.points import Points

            pts = Points.from_values(x)
        if fmt == "npy" and sys.stdout.isatty():
            raise SpecError("--format npy writes binary: redirect stdout to a file (… > out.npy)")
        from gfstool.fis import compile_fis
        from gfstool.fis.rows import evaluate_rows
        from gfstool.sim.notice import show_compile_notice

        show_compile_notice(console)

        y, n_empty = evaluate_rows(compile_fis(spec), pts.x)
        write_output(fmt, names, outs, pts, y, n_empty)
        if n_empty:
            sys.stderr.write(f"note: no rule fired for {n_empty} output value(s); the output default was used\n")
