"""``gfstool validate SPEC``: check a spec or FIS file and say what it holds."""

from __future__ import annotations

import typer

from gfstool.cli.common import handle_errors


def register(app: typer.Typer) -> None:
    @app.command("validate")
    @handle_errors
    def validate_cmd(spec: str = typer.Argument(..., help="Spec YAML or FIS file.")) -> None:
        """Validate a spec (every section) or a FIS file; errors name file:line and the field path."""
        from gfstool.experiment import describe, load_any

        obj = load_any(spec)
        typer.echo(f"ok: {spec}: {describe(obj)}")
