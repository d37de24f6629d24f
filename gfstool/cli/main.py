"""``gfstool`` entry point: the typer app and its global options."""

from __future__ import annotations

from typing import Optional

import typer

from gfstool import __version__
from gfstool.cli import common

app = typer.Typer(
    name="gfstool",
    help="Genetic fuzzy systems: fuzzy controllers tuned by a genetic algorithm against closed-loop simulations.",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
)


def _version(value: bool) -> None:
    if value:
        typer.echo(f"gfstool {__version__}")
        raise typer.Exit()


@app.callback()
def main(
    debug: bool = typer.Option(False, "--debug", help="Show tracebacks on errors."),
    version: Optional[bool] = typer.Option(None, "--version", callback=_version, is_eager=True,
                                           help="Print the version and exit."),
) -> None:
    common.STATE["debug"] = debug


def _register() -> None:
    from gfstool.cli import eval_cmd, export_cmd, schema_cmd, show_cmd, validate_cmd

    for mod in (validate_cmd, eval_cmd, export_cmd, schema_cmd, show_cmd):
        mod.register(app)
    for name in ("import_cmd", "tune_cmd", "simulate_cmd", "plot_cmd", "explain_cmd", "check_cmd", "report_cmd"):
        try:
            mod = __import__(f"gfstool.cli.{name}", fromlist=["register"])
        except ImportError:
            continue
        mod.register(app)


_register()


def run() -> None:
    app()


if __name__ == "__main__":  # pragma: no cover
    run()
