"""``gfstool explain FIS X1 X2 ... [--csv | --json] [--plot FILE]``: why the FIS gave its value at one point."""

from __future__ import annotations

import csv
import math
import sys
from typing import List, Optional

import typer

from gfstool.cli.common import handle_errors, out_console, point_values
from gfstool.errors import SpecError


def _g(v) -> str:
    return "-" if v is None or (isinstance(v, float) and not math.isfinite(v)) else f"{v:.6g}"


def render(e) -> list:
    """Rich tables and lines of an Explanation."""
    import numpy as np
    from rich.table import Table

    spec = e.spec
    items: list = []
    where = ", ".join(f"{v.name} = {x:g}" for v, x in zip(spec.inputs, e.x))
    if not np.array_equal(e.x, e.x_used):
        where += " (clipped to " + ", ".join(f"{v.name} = {x:g}" for v, x in zip(spec.inputs, e.x_used)) + ")"
    items.append(f"FIS {spec.name!r} at {where}")
    for o in e.outputs:
        items.append(f"{o.name} = {o.value:.9g} ({o.defuzzification})"
                     + ("  NO RULE FIRED: default used" if o.no_rule_fired else ""))
    t = Table(title=f"rules that fired ({len(e.fired)} of {len(e.rules)})")
    for col in ("#", "rule", "strength", "memberships (the one that set the strength first)"):
        t.add_column(col, justify="right" if col in ("#", "strength") else "left")
    for o in spec.outputs:
        t.add_column(f"share of {o.name}", justify="right")
        t.add_column("weight", justify="right")
    for r in e.fired:
        ante = sorted(r.antecedents, key=lambda a: f"{a['input']} is {a['term']}" != r.decided_by)
        mus = ", ".join(f"{a['input']} {a['term']} {a['mu']:.4g}" for a in ante)
        row = [str(r.index), r.text, f"{r.strength:.6g}", mus + ("" if r.decided_by else " (product)")]
        for o in spec.outputs:
            row += [_g(r.value_share.get(o.name)), _g(r.weight_share.get(o.name))]
        t.add_row(*row)
    items.append(t)
    if e.not_fired:
        n = Table(title=f"rules that did not fire ({len(e.not_fired)})")
        n.add_column("#", justify="right")
        n.add_column("rule")
        n.add_column("zero membership")
        for r in e.not_fired:
            zero = ", ".join(f"{a['input']} is {a['term']}" for a in r.antecedents if a["mu"] <= 0)
            n.add_row(str(r.index), r.text, zero or "-")
        items.append(n)
    for o in e.outputs:
        if o.aggregated is not None and o.aggregated.max() > 0:
            on = np.flatnonzero(o.aggregated > 0)
            h = o.grid[1] - o.grid[0]
            items.append(f"{o.name}: aggregated set > 0 on [{o.grid[on[0]]:.6g}, {o.grid[on[-1]]:.6g}], height "
                         f"{o.aggregated.max():.6g}, area {o.aggregated.sum() * h:.6g} (grid of {o.grid.size} "
                         "points; --json has it point by point)")
        items.append(f"{o.name}: {o.note}; shares sum to {o.share_sum:.9g}")
    return items


def write_csv(e, out) -> None:
    import numpy as np

    w = csv.writer(out, lineterminator="\n")
    w.writerow(["index", "rule", "fired", "strength", "decided_by", "output", "consequent", "value_share",
                "weight_share", "output_value"])
    values = {o.name: o.value for o in e.outputs}
    for r in e.rules:
        for o in e.spec.outputs:
            if o.name not in r.consequents:
                continue
            vs = r.value_share.get(o.name)
            w.writerow([r.index, r.text, int(r.fired), repr(r.strength), r.decided_by or "",
                        o.name, r.consequents[o.name], "" if vs is None or not np.isfinite(vs) else repr(vs),
                        repr(r.weight_share[o.name]), repr(values[o.name])])


def register(app: typer.Typer) -> None:
    @app.command("explain", context_settings={"ignore_unknown_options": True})
    @handle_errors
    def explain_cmd(
        ctx: typer.Context,
        fis: str = typer.Argument(..., help="FIS file (.fis, spec YAML, or an interchange format)."),
        values: Optional[List[str]] = typer.Argument(None, help="One value per input."),
        as_csv: bool = typer.Option(False, "--csv", help="One CSV row per rule and output."),
        as_json: bool = typer.Option(False, "--json", help="JSON: fired and not_fired rule objects."),
        plot: Optional[str] = typer.Option(None, "--plot", help="Write the rule viewer figure (PNG/SVG/PDF)."),
    ) -> None:
        """Why the FIS gave its value: every rule's firing strength and share of the output."""
        import numpy as np

        from gfstool.fis.explain import explain
        from gfstool.io import load_fis

        spec = load_fis(fis).spec
        names = [v.name for v in spec.inputs]
        if as_csv and as_json:
            raise SpecError("give --csv or --json, not both")
        x = np.array(point_values(ctx, fis, values, names))
        e = explain(spec, x)
        if plot:
            from pathlib import Path

            import matplotlib

            matplotlib.use("Agg")
            from gfstool.plotting.rule_viewer import rule_viewer_figure
            from gfstool.plotting.style import save

            p = Path(plot)
            fmt = p.suffix.lstrip(".").lower() or "png"
            if fmt not in ("png", "svg", "pdf"):
                raise SpecError(f"--plot {plot}: expected a .png, .svg or .pdf file name")
            save(rule_viewer_figure(e), p.parent if str(p.parent) else ".", p.stem, (fmt,))
            if not (as_csv or as_json):
                sys.stderr.write(f"rule viewer: {p}\n")
        if as_json:
            from gfstool.rundir import json_text

            sys.stdout.write(json_text(e.to_dict()))
        elif as_csv:
            write_csv(e, sys.stdout)
        else:
            for item in render(e):
                out_console.print(item)
