"""Shared CLI plumbing: error handling, console, atomic writes, and the command classes that give clean help."""

from __future__ import annotations

import functools
import inspect
import math
import sys
import traceback
from typing import Any, Callable, TypeVar

import typer
import typer.core
from rich.console import Console

from gfstool.errors import GfsError, SpecError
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


# ------------------------------------------------------------------------------------------- clean help
#: metavars by option name (else by type: N for integers, X for floats, TEXT for strings)
METAVARS = {"--set": "PATH=VALUE", "--out": "PATH", "--resume": "DIR", "--scheduler": "ADDRESS",
            "--csv": "FILE", "--fis": "FILE", "--format": "FORMAT", "--controller": "NAME", "--cost": "NAME",
            "--executor": "KIND", "--sweep": "PARAM=LO:HI:N", "--model": "MODEL"}
_TYPE_METAVARS = {int: "N", float: "X", str: "TEXT"}


def _annotation(param: Any) -> Any:
    desc = getattr(param, "type_descriptor", None)
    ann = getattr(desc, "annotation", None)
    args = getattr(ann, "__args__", None)
    return args[0] if args and getattr(ann, "__origin__", None) is list else ann


def _no_type(self: Any, ctx: Any) -> None:
    """A positional argument's help row shows its name only (typer's default adds a ``<str>`` column)."""
    return None


_ARGUMENT_CLASSES: dict[type, type] = {}


def _clean_param(param: Any) -> None:
    """Give ``param`` a man-page metavar: ``--seed N``, flags without one, arguments in capitals."""
    if getattr(param, "param_type_name", "") == "argument":
        param.metavar = param.metavar or param.name.upper() + ("..." if param.nargs != 1 else "")
        cls = type(param)
        if cls not in _ARGUMENT_CLASSES:
            _ARGUMENT_CLASSES[cls] = type(f"Plain{cls.__name__}", (cls,), {"display_type_rich": _no_type})
        param.__class__ = _ARGUMENT_CLASSES[cls]
        return
    if param.metavar is not None:
        return
    if getattr(param, "is_flag", False) or getattr(param, "count", False):
        param.metavar = ""
        return
    long = [o for o in param.opts if o.startswith("--")]
    param.metavar = METAVARS.get(long[0] if long else "", _TYPE_METAVARS.get(_annotation(param), "TEXT"))


def _argument_usage(param: Any) -> str:
    name = param.metavar or param.name.upper()
    return name if param.required else f"[{name}]"


def _take_debug(args: list[str]) -> list[str]:
    """``--debug`` given after the subcommand (before any ``--``): set it and drop it from ``args``."""
    end = args.index("--") if "--" in args else len(args)
    if "--debug" in args[:end]:
        STATE["debug"] = True
        args = [a for i, a in enumerate(args) if not (a == "--debug" and i < end)]
    return args


class _CleanHelp:
    """Option help without typer's ``<int>`` / ``<bool>`` metavars, for a command or a group."""

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        for p in self.params:
            _clean_param(p)

    def get_help_option(self, ctx: Any) -> Any:
        opt = super().get_help_option(ctx)
        if opt is not None:
            _clean_param(opt)
        return opt


class CleanCommand(_CleanHelp, typer.core.TyperCommand):
    """A subcommand whose help reads ``--seed N``, ``--force`` and ``FIS [VALUES]...`` (typer's defaults
    print ``<int>``, ``<bool>`` and ``{fis}``), and which takes the global ``--debug`` after its name too."""

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        if self.help and not self.short_help:
            # the top-level command list shows the first paragraph; typer's rich mode keeps its source line
            # breaks there, so it is given joined (the command's own --help reflows it already)
            first = inspect.cleandoc(self.help).partition("\f")[0].split("\n\n")[0]
            self.short_help = " ".join(first.split())

    def collect_usage_pieces(self, ctx: Any) -> list[str]:
        pieces = [self.options_metavar] if self.options_metavar else []
        return pieces + [_argument_usage(p) for p in self.get_params(ctx) if p.param_type_name == "argument"]

    def parse_args(self, ctx: Any, args: list[str]) -> list[str]:
        return super().parse_args(ctx, _take_debug(list(args)))


#: click's exception classes as typer uses them (typer >= 0.2x vendors its own click): found by name in the MRO
#: of typer's public BadParameter, so they are right with either click
_CLICK_CLASSES = {c.__name__: c for c in typer.BadParameter.__mro__}
_USAGE_ERROR, _CLICK_EXCEPTION = _CLICK_CLASSES["UsageError"], _CLICK_CLASSES["ClickException"]


class CleanGroup(_CleanHelp, typer.core.TyperGroup):
    """The top-level group, with the same clean option help as ``CleanCommand``; a usage error (unknown option,
    missing argument, bad option value) is one ``error:`` line like every other error, exit code 2."""

    def main(self, *args: Any, standalone_mode: bool = True, **kwargs: Any) -> Any:
        if not standalone_mode:
            return super().main(*args, standalone_mode=False, **kwargs)
        try:
            rc = super().main(*args, standalone_mode=False, **kwargs)
        except _USAGE_ERROR as exc:
            path = exc.ctx.command_path if exc.ctx is not None else "gfstool"
            error_line(f"{path}: {exc.format_message()} (see '{path} --help')")
            sys.exit(exc.exit_code)
        except _CLICK_EXCEPTION as exc:
            error_line(exc.format_message())
            sys.exit(exc.exit_code)
        except typer.Abort:
            error_line("interrupted")
            sys.exit(130)
        sys.exit(rc if isinstance(rc, int) else 0)


class App(typer.Typer):
    """``typer.Typer`` whose commands are ``CleanCommand`` unless a command asks for another class."""

    def command(self, *args: Any, cls: Any = None, **kwargs: Any) -> Any:
        return super().command(*args, cls=cls or CleanCommand, **kwargs)


def point_values(ctx: typer.Context, fis: str, values: list[str] | None, names: list[str]) -> list[float]:
    """The input values of ``eval`` / ``explain`` (negative numbers pass as values, so a mistyped option lands
    here: it is named with the closest of the command's own options, from ``ctx``); a SpecError names what is
    wrong."""
    from gfstool.spec.wording import did_you_mean

    options = [o for param in ctx.command.get_params(ctx) for o in param.opts if o.startswith("--")]
    for v in values or []:
        if v.startswith("-"):
            try:
                float(v)
            except ValueError:
                raise SpecError(f"no such option: {v}{did_you_mean(v, options)}") from None
    if not values or len(values) != len(names):
        raise SpecError(f"{fis}: expected {len(names)} input value(s) ({', '.join(names)}), got {len(values or [])}")
    try:
        x = [float(v) for v in values]
    except ValueError:
        raise SpecError(f"input values must be numbers, got {values}") from None
    if not all(math.isfinite(v) for v in x):
        raise SpecError("input values must be finite numbers")
    return x
