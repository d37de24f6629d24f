"""How the commands print results: rich tables of a ``Report`` (``simulate``, the report a ``tune`` ends
with) and of plain (title, columns, rows) tables (``tune``'s summary and seed study). First column left, the
others right-aligned; stdout (``out_console``). A reader's ``FormatWarning``s go to stderr as one line each
(``report_warnings``: ``import``, ``eval``)."""

from __future__ import annotations

import contextlib
import sys
import warnings
from typing import TYPE_CHECKING, Any, Sequence

from gfstool.cli.common import out_console

if TYPE_CHECKING:
    from rich.console import Group
    from rich.table import Table

    from gfstool.cases.base import Report


def cell(v: Any) -> str:
    """A report cell: floats to 6 significant digits, None as '-'."""
    if isinstance(v, float):
        return f"{v:.6g}"
    return "-" if v is None else str(v)


def table(title: str, cols: Sequence[str], rows: Sequence[Sequence[str]],
          caption: str | None = None) -> Table | Group:
    """A rich table of already formatted cells: the first column (and any column named like it) left-aligned.
    ``caption``: a paragraph under the table, wrapped at the terminal's width (rich's own caption wraps at the
    table's, a narrow column for a two-column table)."""
    from rich.console import Group
    from rich.table import Table
    from rich.text import Text

    t = Table(title=title)
    for c in cols:
        t.add_column(c, justify="right" if c not in cols[:1] else "left")
    for r in rows:
        t.add_row(*r)
    return t if caption is None else Group(t, Text(caption, style="table.caption"))


def print_report(report: Report) -> None:
    """Every table of ``report`` (cells through ``cell``), then its notes, one per line."""
    for title, cols, rows in report.tables:
        out_console.print(table(title, cols, [[cell(v) for v in r] for r in rows]))
    for n in report.notes:
        out_console.print(n)



@contextlib.contextmanager
def report_warnings():
    """Print each FormatWarning (a name a reader had to change, MF lines read positionally) as one line."""
    from gfstool.formats.names import FormatWarning

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", FormatWarning)
        try:
            yield
        finally:
            for w in caught:
                if issubclass(w.category, FormatWarning):
                    sys.stderr.write(f"warning: {w.message}\n")
                else:
                    warnings.showwarning(w.message, w.category, w.filename, w.lineno)


__all__ = ["cell", "print_report", "report_warnings", "table"]
