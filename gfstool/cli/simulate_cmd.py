"""``gfstool simulate SPEC [--fis FILE] [--controller NAME] [--json]``; ``--sweep`` runs the case's robustness
sweep instead (``Case.sweep``: the F-4 case's; the others reject it naming the case)."""

from __future__ import annotations

import sys
from typing import List, Optional

import typer

from gfstool.cli.common import console, handle_errors
from gfstool.cli.render import print_report
from gfstool.errors import SpecError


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
        header = None
        if fis:
            loaded = load_fis(fis)
            fis_spec = loaded.spec
            header = loaded.header or None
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
            report = case.sweep(sweep, controller, fis_spec, out=out)
        else:
            report = case.simulate(fis_spec, controller, fis_header=header)
        from gfstool.coverage import add_to_report

        add_to_report(case, report, fis_spec, header, trace_dir, trace_scenario, as_json)
        if as_json:
            sys.stdout.write(json_text(report.data))
        else:
            print_report(report)
