"""``gfstool export SPEC_OR_FIS --format F [-o FILE]``."""

from __future__ import annotations

import sys
from typing import Optional

import typer

from gfstool.cli.common import atomic_write_text, handle_errors
from gfstool.errors import SpecError

#: every format ``export --format`` writes: the thesis notation, then ``gfstool.formats.FORMATS`` (imported
#: only when a command runs, to keep start-up fast; tests/cli/test_cli.py checks the two lists agree)
EXPORT_FORMATS = ("thesis", "matlab", "fll", "fcl", "fml", "json", "yaml", "c", "python")


def export_text(spec, fmt: str, source_spec: str | None, bare: bool, dialect: str | None) -> str:
    from gfstool import formats

    if fmt not in EXPORT_FORMATS:
        raise SpecError(f"--format {fmt!r}: unknown format{formats.suggest_format(fmt, EXPORT_FORMATS)}; "
                        f"formats: {', '.join(EXPORT_FORMATS)}")
    if fmt == "thesis":  # through the registry, so display names travel in the header
        return formats.export(spec, "thesis", bare=bare, source_spec=source_spec)
    opts = {"dialect": dialect} if dialect else {}
    return formats.export(spec, fmt, **opts)


def register(app: typer.Typer) -> None:
    @app.command("export")
    @handle_errors
    def export_cmd(
        source: str = typer.Argument(..., help="Spec YAML or FIS file."),
        fmt: str = typer.Option("thesis", "--format", "-f", metavar="FORMAT",
                                help="One of: " + ", ".join(EXPORT_FORMATS) + "."),
        out: Optional[str] = typer.Option(None, "-o", "--out", help="Output file (default: stdout)."),
        bare: bool = typer.Option(False, "--bare", help="thesis: the string only, without the '#' header."),
        dialect: Optional[str] = typer.Option(None, "--dialect", metavar="DIALECT", help="fcl: iec or fuzzylite."),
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
