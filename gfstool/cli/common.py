"""Shared CLI plumbing: error handling, console, loading FIS arguments, atomic writes."""

from __future__ import annotations

import functools
import sys
import traceback
from typing import Any, Callable, TypeVar

import typer
from rich.console import Console

from gfstool.errors import GfsError
from gfstool.files import atomic_write_text, read_text  # noqa: F401 - re-exported for the commands

F = TypeVar("F", bound=Callable[..., Any])

console = Console(stderr=True, highlight=False, soft_wrap=True)
out_console = Console(highlight=False)
STATE = {"debug": False}


MAX_LINE = 1000  # characters of one error line; a message quoting a huge input line is cut


def _cut(line: str) -> str:
    return line if len(line) <= MAX_LINE else f"{line[:MAX_LINE]}... ({len(line) - MAX_LINE} more characters)"


def error_line(msg: str) -> None:
    lines = str(msg).splitlines() or [""]
    sys.stderr.write(f"error: {_cut(lines[0])}\n")
    for extra in lines[1:]:
        sys.stderr.write(f"  {_cut(extra)}\n")


def handle_errors(fn: F) -> F:
    """Turn GfsError (and, without --debug, any other exception) into a short message and exit code."""

    @functools.wraps(fn)
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        try:
            return fn(*args, **kwargs)
        except (typer.Exit, typer.Abort, SystemExit):
            raise
        except GfsError as exc:
            if STATE["debug"]:
                traceback.print_exc()
            error_line(str(exc))
            raise typer.Exit(exc.exit_code) from None
        except KeyboardInterrupt:
            error_line("interrupted")
            raise typer.Exit(130) from None
        except Exception as exc:  # noqa: BLE001 - the CLI promises no traceback without --debug
            if STATE["debug"]:
                traceback.print_exc()
            error_line(f"internal error: {type(exc).__name__}: {exc} (run with --debug for the traceback)")
            raise typer.Exit(70) from None

    return wrapper  # type: ignore[return-value]
