"""``gfstool import FILE [--format F] -o SPEC.yaml``: read an interchange file into a gfstool spec."""

from __future__ import annotations

import sys
from typing import Optional

import typer

from gfstool.cli.common import atomic_write_text, handle_errors, read_text
from gfstool.cli.render import report_warnings
from gfstool.errors import SpecError


def register(app: typer.Typer) -> None:
    @app.command("import")
    @handle_errors
    def import_cmd(
        source: str = typer.Argument(..., help="A .fis (MATLAB/Octave or thesis), .fll, .fcl, .fml/.xml or .json file."),
        fmt: Optional[str] = typer.Option(None, "--format", "-f", help="matlab|fll|fcl|fml|json|yaml|thesis (default: detect)"),
        out: Optional[str] = typer.Option(None, "-o", "--out", help="Spec YAML to write (default: stdout)."),
    ) -> None:
        """Import a FIS from another tool's format into a gfstool spec YAML (written atomically with -o)."""
        from pathlib import Path

        from gfstool import formats
        from gfstool.formats.yamlspec import fis_to_yaml
        from gfstool.io import load_fis

        with report_warnings():
            if fmt is None:
                loaded = load_fis(source)
                spec, fmt_used = loaded.spec, loaded.fmt
            else:
                fmt_used = fmt.lower()
                if fmt_used not in formats.IMPORTABLE:
                    known = sorted(formats.IMPORTABLE)
                    raise SpecError(f"--format {fmt!r}: unknown format{formats.suggest_format(fmt, known)}; "
                                    f"expected one of {', '.join(known)}")
                spec = formats.import_text(read_text(source), fmt_used, source)
        text = fis_to_yaml(spec, f"imported by gfstool from {Path(source).name} ({fmt_used})")
        if out:
            atomic_write_text(out, text)
            sys.stderr.write(f"wrote {out}\n")
        else:
            sys.stdout.write(text)
