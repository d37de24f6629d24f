"""``gfstool report RUN_DIR [-o report.html]``: a self-contained HTML report of a run (works offline)."""

from __future__ import annotations

from pathlib import Path
from typing import Optional

import typer

from gfstool.cli.common import atomic_write_text, handle_errors


def register(app: typer.Typer) -> None:
    @app.command("report")
    @handle_errors
    def report_cmd(
        run_dir: str = typer.Argument(..., help="A run directory (gfstool tune --out DIR)."),
        out: Optional[str] = typer.Option(None, "--out", "-o", help="HTML file (default: RUN_DIR/report.html)."),
    ) -> None:
        """Write one HTML file: spec, GA history, best FIS, partitions, control surface, responses beside the
        thesis's values, rule coverage and a time slider showing which rules acted."""
        from gfstool.report import build_report

        target = Path(out) if out else Path(run_dir) / "report.html"
        atomic_write_text(target, build_report(run_dir))
        typer.echo(str(target))
