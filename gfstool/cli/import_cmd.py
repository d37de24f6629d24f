"""``gfstool import FILE [--format F] -o SPEC.yaml``: read an interchange file into a gfstool spec."""

from __future__ import annotations

import sys
from typing import Optional

import typer

from gfstool.cli.common import atomic_write_text, handle_errors, read_text
from gfstool.errors import SpecError


def register(app: typer.Typer) -> None:
    @app.command("import")
    @handle_errors
    def import_cmd(
        source: str = typer.Argument(..., help="A .fis (MATLAB/Octave or thesis), .fll, .fcl, .fml/.xml or .json file."),
        fmt: Optional[str] = typer.Option(None, "--format", "-f", help="matlab|fll|fcl|fml|json|thesis (default: detect)"),
        out: Optional[str] = typer.Option(None, "-o", "--out", help="Spec YAML to write (default: stdout)."),
    ) -> None:
        """Import a FIS from another tool's format into a gfstool spec YAML (written atomically with -o)."""
        from pathlib import Path

        from gfstool import formats
        from gfstool.spec.wording import did_you_mean
        from gfstool.io import LoadedFis, fis_to_yaml, load_fis
        from gfstool.notation import from_string as thesis_from_string

        if fmt is None:
            loaded: LoadedFis = load_fis(source)
            spec, fmt_used = loaded.spec, loaded.fmt
        else:
            fmt_used = fmt.lower()
            text = read_text(source)
            if fmt_used == "thesis":
                spec = thesis_from_string(text, source)
            elif fmt_used in formats.FORMATS:
                spec = formats.import_text(text, fmt_used, source)
            else:
                known = ["thesis", *sorted(formats.IMPORTABLE)]
                raise SpecError(f"--format {fmt!r}: unknown format{did_you_mean(fmt, known)}; "
                                f"expected one of {', '.join(known)}")
        text = fis_to_yaml(spec, f"imported by gfstool from {Path(source).name} ({fmt_used})")
        if out:
            atomic_write_text(out, text)
            sys.stderr.write(f"wrote {out}\n")
        else:
            sys.stdout.write(text)
