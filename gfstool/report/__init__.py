"""``gfstool report RUN_DIR``: one self-contained, offline HTML page about a tuning run."""

from __future__ import annotations

from pathlib import Path


def build_report(run_dir: str | Path) -> str:
    """The report's HTML text (plotly needed: the ``report`` extra)."""
    from gfstool.report.data import collect
    from gfstool.report.html import _plotly, render

    _plotly()  # the one-line install hint before any simulation
    return render(collect(run_dir))


__all__ = ["build_report"]
