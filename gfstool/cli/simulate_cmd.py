"""``gfstool simulate SPEC [--fis FILE] [--controller NAME] [--json]``."""

from __future__ import annotations

import sys
from typing import List, Optional

import typer
from rich.table import Table

from gfstool.cli.common import console, handle_errors, out_console
from gfstool.errors import SpecError


def _cell(v) -> str:
    if isinstance(v, float):
        return f"{v:.6g}"
    return "-" if v is None else str(v)


def print_report(report) -> None:
    for title, cols, rows in report.tables:
        t = Table(title=title)
        for c in cols:
            t.add_column(c, justify="right" if c not in cols[:1] else "left")
        for r in rows:
            t.add_row(*[_cell(v) for v in r])
        out_console.print(t)
    for n in report.notes:
        out_console.print(n)


def register(app: typer.Typer) -> None:
    @app.command("simulate")
    @handle_errors
    def simulate_cmd(
        spec: Optional[str] = typer.Argument(None, help="Experiment spec YAML (default: the spec named in --fis)."),
        fis: Optional[str] = typer.Option(None, "--fis", help="Simulate this FIS instead of the spec's own."),
        controller: Optional[str] = typer.Option(None, "--controller", help="A controller named in the spec."),
        set_: Optional[List[str]] = typer.Option(None, "--set", help="Override a spec field: PATH=VALUE."),
        sweep: Optional[str] = typer.Option(None, "--sweep", help="PARAM=LO:HI:N robustness sweep (F-4)."),
        out: Optional[str] = typer.Option(None, "--out", "-o", help="Directory for sweep figures."),
        as_json: bool = typer.Option(False, "--json", help="Print the metrics (and rule coverage) as JSON."),
        trace_dir: Optional[str] = typer.Option(None, "--trace", help="Write every rule's firing strength at "
                                                "every step of one scenario to DIR (trace.csv, trace.json)."),
        trace_scenario: Optional[str] = typer.Option(None, "--trace-scenario", help="Scenario to trace "
                                                     "(default: the first)."),
    ) -> None:
        """Simulate a controller in closed loop and print its metrics (beside the thesis's values)."""
        from gfstool.experiment import load_experiment
        from gfstool.io import load_fis
        from gfstool.rundir import json_text, spec_lookup_error, spec_of_fis
        from gfstool.sim.notice import show_compile_notice

        show_compile_notice(console)

        fis_spec = None
        options: dict = {}
        if fis:
            loaded = load_fis(fis)
            fis_spec = loaded.spec
            if loaded.header:
                options["fis_header"] = loaded.header
            if spec is None:
                spec = spec_of_fis(fis) or loaded.source_spec  # a run directory's own resolved spec first
                if spec is None:
                    raise SpecError(f"{fis}: its header names no spec; give the spec: gfstool simulate SPEC --fis {fis}")
                missing = spec_lookup_error(fis, spec)
                if missing is not None:
                    raise missing
        if spec is None:
            raise SpecError("give a SPEC (or --fis FILE whose header names its spec)")
        exp = load_experiment(spec, list(set_ or []))
        case = exp.load_case()
        if sweep:
            options["sweep"] = sweep
            options["out"] = out
        report = case.simulate(fis_spec, controller, **options)
        from gfstool.coverage import add_to_report

        add_to_report(case, report, fis_spec, options.get("fis_header"), trace_dir, trace_scenario, as_json)
        if as_json:
            sys.stdout.write(json_text(report.data))
        else:
            print_report(report)
