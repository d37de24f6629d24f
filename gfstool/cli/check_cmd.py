"""``gfstool check FIS [--strict] [--json]``: static analysis of the partitions and rules."""

from __future__ import annotations

import sys

import typer

from gfstool.cli.common import handle_errors


def register(app: typer.Typer) -> None:
    @app.command("check")
    @handle_errors
    def check_cmd(
        fis: str = typer.Argument(..., help="FIS file or spec YAML."),
        strict: bool = typer.Option(False, "--strict", help="Exit 1 when there is any finding."),
        as_json: bool = typer.Option(False, "--json", help="Print the findings as JSON."),
    ) -> None:
        """Find input regions where no rule fires, empty grid cells, duplicate or contradictory rules, and MFs
        outside their range or never reaching 1; one line per finding."""
        from gfstool.check import check
        from gfstool.io import load_fis

        spec = load_fis(fis).spec
        findings = check(spec)
        if as_json:
            from gfstool.rundir import json_text

            sys.stdout.write(json_text({"fis": spec.name, "findings": [f.to_dict() for f in findings]}))
        else:
            for f in findings:
                sys.stdout.write(f.line() + "\n")
            if not findings:
                sys.stdout.write(f"{fis}: no findings\n")
        if strict and findings:
            raise typer.Exit(1)
