"""``gfstool`` entry point: the typer app, its global options and its commands.

Commands are registered statically from ``COMMANDS``: a command module that fails to import is an error at
start-up with its real traceback, never a missing command.
"""

from __future__ import annotations

import sys
import warnings
from typing import Optional

import typer

from gfstool import __version__
from gfstool.cli import (
    check_cmd,
    common,
    eval_cmd,
    explain_cmd,
    export_cmd,
    import_cmd,
    plot_cmd,
    report_cmd,
    schema_cmd,
    show_cmd,
    simulate_cmd,
    tune_cmd,
    validate_cmd,
)

app = common.App(
    name="gfstool",
    help="Genetic fuzzy systems: fuzzy controllers tuned by a genetic algorithm against closed-loop simulations.",
    cls=common.CleanGroup,
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
)

#: the subcommands, in the order ``gfstool --help`` lists them; each module has ``register(app)``
COMMANDS = [
    validate_cmd,
    eval_cmd,
    show_cmd,
    export_cmd,
    import_cmd,
    schema_cmd,
    tune_cmd,
    simulate_cmd,
    plot_cmd,
    explain_cmd,
    check_cmd,
    report_cmd,
]


def _version(value: bool) -> None:
    if value:
        typer.echo(f"gfstool {__version__}")
        raise typer.Exit()


@app.callback()
def main(
    debug: bool = typer.Option(False, "--debug", help="Show tracebacks on errors (before or after the command)."),
    version: Optional[bool] = typer.Option(None, "--version", callback=_version, is_eager=True,
                                           help="Print the version and exit."),
) -> None:
    common.STATE["debug"] = debug
    if not debug:
        warnings.showwarning = _one_line_warning


_show_warning = warnings.showwarning


def _one_line_warning(message, category, filename, lineno, file=None, line=None) -> None:
    """gfstool's own warnings (a reader's FormatWarning: a feature read approximately) as one ``warning:`` line
    on stderr, without the source line of gfstool that raised it (``--debug`` shows Python's form)."""
    if getattr(category, "__module__", "").startswith("gfstool."):
        sys.stderr.write(f"warning: {message}\n")
    else:
        _show_warning(message, category, filename, lineno, file, line)


for _module in COMMANDS:
    _module.register(app)


def run() -> None:
    app()


if __name__ == "__main__":  # pragma: no cover
    run()
