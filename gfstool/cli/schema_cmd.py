"""``gfstool schema``: the JSON Schema of the spec files, for editor validation and completion."""

from __future__ import annotations

import json
import sys
from typing import Optional

import typer

from gfstool.cli.common import atomic_write_text, handle_errors


def register(app: typer.Typer) -> None:
    @app.command("schema")
    @handle_errors
    def schema_cmd(
        which: str = typer.Option("experiment", "--model", help="experiment|fis"),
        out: Optional[str] = typer.Option(None, "-o", "--out", help="Write to a file instead of stdout."),
    ) -> None:
        """Print the JSON Schema of spec YAML files (point your editor's YAML plugin at it)."""
        from gfstool.experiment import json_schema

        text = json.dumps(json_schema(which), indent=2) + "\n"
        if out:
            atomic_write_text(out, text)
        else:
            sys.stdout.write(text)
