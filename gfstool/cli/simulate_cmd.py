"""``gfstool simulate SPEC [--fis FILE] [--controller NAME] [--json]``."""

from __future__ import annotations

import json
import sys
from typing import List, Optional

import typer
from rich.table import Table

from gfstool.cli.common import handle_errors, out_console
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


def _coverage(case, report, fis_spec, header, trace_dir, scenario, as_json) -> None:
    """Rule coverage into the report (cases that record traces); the trace files with --trace."""
    from gfstool import coverage as cov

    if trace_dir or scenario:
        scenario = cov.scenario_name(case, scenario)  # one-line error for a case without traces / bad name
    elif not as_json or not cov.supports_traces(case):
        return
    trs = cov.traces(case, fis_spec, header, all_scenarios=True)
    report.data["rule_coverage"] = cov.coverage_doc(trs)
    if trace_dir:
        tr = next(t for t in trs if t.scenario == scenario)
        paths = cov.write_trace(tr, trace_dir)
        report.notes.append(f"rule trace of scenario {tr.scenario!r} ({tr.t.size} steps; recomputed control "
                            f"matches the simulated one to {tr.control_error:.2g}): " + ", ".join(paths))
        report.tables.append(_coverage_table(report.data["rule_coverage"], tr.scenario))


def _coverage_table(doc, scenario):
    rows = [[r["index"], r["rule"], f"{100 * r['time_fired']:.1f} %",
             ", ".join(f"{100 * v:.1f} %" for v in r["mean_weight_share"].values()), f"{r['max_strength']:.3g}"]
            for r in doc["scenarios"][scenario]["rules"]]
    return (f"rule coverage, scenario {scenario!r} (time firing above {doc['threshold']:g})",
            ["#", "rule", "time fired", "mean weight share", "max strength"], rows)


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

        fis_spec = None
        options: dict = {}
        if fis:
            loaded = load_fis(fis)
            fis_spec = loaded.spec
            if loaded.header:
                options["fis_header"] = loaded.header
            if spec is None:
                spec = loaded.source_spec
                if spec is None:
                    raise SpecError(f"{fis}: its header names no spec; give the spec: gfstool simulate SPEC --fis {fis}")
        if spec is None:
            raise SpecError("give a SPEC (or --fis FILE whose header names its spec)")
        exp = load_experiment(spec, list(set_ or []))
        case = exp.load_case()
        if sweep:
            options["sweep"] = sweep
            options["out"] = out
        report = case.simulate(fis_spec, controller, **options)
        _coverage(case, report, fis_spec, options.get("fis_header"), trace_dir, trace_scenario, as_json)
        if as_json:
            sys.stdout.write(json.dumps(report.data, indent=2, default=float) + "\n")
        else:
            print_report(report)
