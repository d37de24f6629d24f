"""``gfstool show FIS``: the readable form of a controller: variables, MFs and the rule grid in labels."""

from __future__ import annotations

from typing import TYPE_CHECKING

import typer

from gfstool.cli.common import handle_errors, out_console

if TYPE_CHECKING:
    from rich.table import Table


def render(spec) -> list[Table]:
    from rich.table import Table

    from gfstool.fis.compiled import compile_fis
    from gfstool.fis.hedges import clause_text
    from gfstool.formats.thesis import format_number

    tables = []
    t = Table(title=f"FIS {spec.name} ({spec.type}; and={spec.and_}, or={spec.or_}, "
                    f"implication={spec.implication}, aggregation={spec.aggregation}, "
                    f"defuzzification={spec.defuzzification})")
    for col in ("variable", "kind", "range", "term", "shape", "parameters"):
        t.add_column(col)
    for kind, variables in (("input", spec.inputs), ("output", spec.outputs)):
        for v in variables:
            label = kind
            if kind == "output" and (spec.type == "hybrid" or v.defuzzification or v.aggregation):
                # per-output engine and operators (hybrid FIS, fuzzylite's per-output settings)
                label = f"output ({spec.output_kind(v)}, {spec.output_defuzz(v)}, {spec.output_aggregation(v)})"
            for i, term in enumerate(v.terms):
                t.add_row(v.name if i == 0 else "", label if i == 0 else "",
                          f"[{format_number(v.range[0])}, {format_number(v.range[1])}]" if i == 0 else "",
                          term.name, term.type, term.formula if term.formula is not None
                          else ", ".join(format_number(p) for p in term.params))
    tables.append(t)
    c = compile_fis(spec)
    if c.n_in == 2 and all((c.ante >= 0).all(axis=1)) and c.n_rules == len(spec.inputs[0].terms) * len(spec.inputs[1].terms) \
            and not c.neg.any() and not c.hedged and (c.weight == 1).all():
        a, b = spec.inputs
        for o, out in enumerate(spec.outputs):
            g = Table(title=f"rules -> {out.name} (rows {a.name}, columns {b.name})")
            g.add_column(f"{a.name} \\ {b.name}")
            for term in b.terms:
                g.add_column(term.name)
            for i, ta in enumerate(a.terms):
                cells = []
                for j in range(len(b.terms)):
                    k = int(c.cons[i * len(b.terms) + j, o])
                    cells.append(out.terms[k].name if k >= 0 else "-")
                g.add_row(ta.name, *cells)
            tables.append(g)
    else:
        r = Table(title="rules")
        r.add_column("#")
        r.add_column("rule")
        for i in range(c.n_rules):
            clauses = []
            for j, v in enumerate(spec.inputs):
                k = int(c.ante[i, j])
                if k >= 0:
                    clauses.append(clause_text(v.name, c.hedge[i, j], bool(c.neg[i, j]), v.terms[k].name))
            for j, v in enumerate(spec.outputs):  # chained outputs
                k = int(c.ante_out[i, j])
                if k >= 0:
                    clauses.append(clause_text(v.name, c.hedge_out[i, j], bool(c.neg_out[i, j]), v.terms[k].name))
            cons = [clause_text(o.name, c.cons_hedge[i, q], False, o.terms[int(c.cons[i, q])].name)
                    for q, o in enumerate(spec.outputs) if c.cons[i, q] >= 0]
            if not cons:
                continue
            text = f"if {(' and ' if c.conn[i] == 0 else ' or ').join(clauses)} then {', '.join(cons)}"
            if c.weight[i] != 1:
                text += f" with {format_number(c.weight[i])}"
            r.add_row(str(i + 1), text)
        tables.append(r)
    return tables


def register(app: typer.Typer) -> None:
    @app.command("show")
    @handle_errors
    def show_cmd(fis: str = typer.Argument(..., help="FIS file or spec YAML.")) -> None:
        """Show a FIS as tables: variables, MFs, and the rule grid in linguistic labels."""
        from gfstool.io import load_fis

        for table in render(load_fis(fis).spec):
            out_console.print(table)
