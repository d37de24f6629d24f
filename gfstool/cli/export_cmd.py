"""``gfstool export SPEC_OR_FIS --format F [-o FILE]``."""

from __future__ import annotations

import sys
from typing import Optional

import typer

from gfstool.cli.common import atomic_write_text, handle_errors
from gfstool.errors import SpecError


def export_text(spec, fmt: str, source_spec: str | None, bare: bool, dialect: str | None) -> str:
    from gfstool import notation as thesis

    if fmt == "thesis":
        return (thesis.to_string(spec) + "\n") if bare else thesis.to_file_text(spec, source_spec)
    try:
        from gfstool import formats
        export = formats.export  # type: ignore[attr-defined]
    except (ImportError, AttributeError):
        raise SpecError(f"unknown format {fmt!r}; this build knows: thesis") from None
    opts = {"dialect": dialect} if dialect else {}
    return export(spec, fmt, **opts)


def register(app: typer.Typer) -> None:
    @app.command("export")
    @handle_errors
    def export_cmd(
        source: str = typer.Argument(..., help="Spec YAML or FIS file."),
        fmt: str = typer.Option("thesis", "--format", "-f", help="thesis|matlab|fll|fcl|fml|json|c|python"),
        out: Optional[str] = typer.Option(None, "-o", "--out", help="Output file (default: stdout)."),
        bare: bool = typer.Option(False, "--bare", help="thesis: the string only, without the '#' header."),
        dialect: Optional[str] = typer.Option(None, "--dialect", help="fcl: iec|fuzzylite"),
    ) -> None:
        """Write a FIS in another format (written atomically with -o)."""
        from gfstool.io import load_fis

        loaded = load_fis(source)
        src = loaded.source_spec or (source if loaded.fmt == "yaml" else None)
        text = export_text(loaded.spec, fmt.lower(), src, bare, dialect)
        if out:
            atomic_write_text(out, text)
            sys.stderr.write(f"wrote {out}\n")
        else:
            sys.stdout.write(text)
