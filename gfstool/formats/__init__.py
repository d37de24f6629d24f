"""Every format a FIS is read from or written to, in one registry: one module per format with
``to_string(spec, **opts) -> str`` and (where the format can be read) ``from_string(text, source) -> FisSpec``.
See docs/formats.md.

``ENTRIES`` lists each format's name, module, suffixes, whether it can be read, and a description; a format's
module is imported the first time the format is used (read, written, or ``FORMATS[name]``), so that a run
writing ``best.fis`` in the thesis notation does not import the XML, C and Python writers. ``FORMATS`` maps a
format name to its module (imported on access); every module declares ``NAME``, ``SUFFIXES``, ``IMPORTABLE``
and ``DESCRIPTION``, equal to its entry (tests/formats/test_formats.py). ``c`` and ``python`` are export-only
(generated code cannot be read back). The spec YAML (``yaml``) and the thesis notation (``thesis``) are formats
like the others, and ``detect`` is the one place that decides which reader reads a file.
"""

from __future__ import annotations

import importlib
import re
from collections.abc import Iterator, Mapping
from dataclasses import dataclass
from types import ModuleType
from typing import TYPE_CHECKING, Any

from gfstool.errors import SpecError

if TYPE_CHECKING:
    from gfstool.spec.fis import FisSpec


@dataclass(frozen=True)
class FormatEntry:
    """One format of the registry; ``module`` is its module's name inside ``gfstool.formats``."""

    name: str
    module: str
    suffixes: tuple[str, ...]
    importable: bool
    description: str

    def load(self) -> ModuleType:
        """The format's module (imported on the first call)."""
        return importlib.import_module(f"{__name__}.{self.module}")


#: the formats, in the order ``FORMATS`` lists them
ENTRIES: tuple[FormatEntry, ...] = (
    FormatEntry("matlab", "matlab", (".fis",), True, "MATLAB/Octave Fuzzy Logic Toolbox .fis"),
    FormatEntry("fll", "fll", (".fll",), True, "fuzzylite FuzzyLite Language"),
    FormatEntry("fcl", "fcl", (".fcl",), True, "IEC 61131-7 Fuzzy Control Language (dialect iec | fuzzylite)"),
    FormatEntry("fml", "fml", (".fml", ".xml"), True, "IEEE 1855 Fuzzy Markup Language (XML)"),
    FormatEntry("json", "jsonspec", (".json",), True, "the FisSpec as JSON (exact)"),
    FormatEntry("yaml", "yamlspec", (".yaml", ".yml"), True, "gfstool spec YAML (a fis: section or a bare FIS)"),
    # .fis is shared with MATLAB: ``detect`` decides by content
    FormatEntry("thesis", "thesis", (".fis",), True,
                "the thesis notation (Mamdani, triangles and trapezoids, a full rule grid)"),
    FormatEntry("c", "ccode", (".c",), False, "self-contained C99 code, libm only (export only)"),
    FormatEntry("python", "pycode", (".py",), False,
                "self-contained Python code, standard library only (export only)"),
)
_BY_NAME = {e.name: e for e in ENTRIES}


class _Modules(Mapping[str, ModuleType]):
    """Format name -> module, importing a module when it is first looked up (iterating imports nothing)."""

    def __getitem__(self, name: str) -> ModuleType:
        return _BY_NAME[name].load()

    def __iter__(self) -> Iterator[str]:
        return iter(_BY_NAME)

    def __len__(self) -> int:
        return len(_BY_NAME)

    def __repr__(self) -> str:
        return f"<gfstool formats: {', '.join(_BY_NAME)}>"


#: format name -> its module (imported on access)
FORMATS: Mapping[str, ModuleType] = _Modules()
#: formats that ``import_text`` reads
IMPORTABLE = tuple(e.name for e in ENTRIES if e.importable)
#: formats that are written only
EXPORT_ONLY = tuple(e.name for e in ENTRIES if not e.importable)


def suggest_format(fmt: str, names) -> str:
    """`` (did you mean 'x'?)`` for an unknown format name among ``names``: the format that writes the suffix
    ``fmt`` names (``fis`` -> ``matlab``), else the closest name, else ``''``."""
    from gfstool.spec.wording import did_you_mean

    suffix = "." + fmt.lower().lstrip(".")
    owners = [e.name for e in ENTRIES if suffix in e.suffixes and e.name in names]
    if owners:
        return f" (did you mean {owners[0]!r}, the {suffix} format?)"
    return did_you_mean(fmt, names)


def entry(fmt: str) -> FormatEntry:
    """The registry entry of ``fmt`` (any case); SpecError naming the closest format when there is none."""
    try:
        return _BY_NAME[fmt.lower()]
    except KeyError:
        raise SpecError(f"unknown format {fmt!r}{suggest_format(fmt, _BY_NAME)}; "
                        f"known formats: {', '.join(_BY_NAME)}") from None


def _module(fmt: str) -> ModuleType:
    return entry(fmt).load()


def export(spec: FisSpec, fmt: str, **opts) -> str:
    """Write ``spec`` in format ``fmt``. Options are format-specific (``fcl``: ``dialect='iec'|'fuzzylite'``;
    ``c``: ``name``; ``thesis``: ``bare``). Raises ExportError when the format cannot express ``spec``."""
    return _module(fmt).to_string(spec, **opts)


def import_text(text: str, fmt: str, source: str = "<string>") -> FisSpec:
    """Read a FIS written in ``fmt``; ParseError names ``source:line`` on bad input."""
    e = entry(fmt)
    if not e.importable:
        raise SpecError(f"{source}: format {e.name!r} is export-only (generated code cannot be read back); "
                        f"importable formats: {', '.join(IMPORTABLE)}")
    return e.load().from_string(text, source=source)


def suffix_of(fmt: str) -> str:
    """The usual file suffix of a format, e.g. ``.fis``."""
    return entry(fmt).suffixes[0]


_TUPLE = re.compile(r"^\s*\(\s*[-+.0-9]")


def sniff_thesis(text: str) -> bool:
    """True when the first line that is not a ``#`` comment starts a membership tuple ``(number``."""
    stripped = text.lstrip()
    if not stripped.startswith(("(", "#")):
        return False
    first = next((ln for ln in stripped.splitlines() if ln.strip() and not ln.lstrip().startswith("#")), "")
    return bool(_TUPLE.match(first))


def _sniff(text: str) -> str | None:
    """The format a text's content shows, None when it shows none."""
    start = text.lstrip()
    head = [ln.strip() for ln in start.splitlines()[:50]]
    if start.startswith("<"):
        return "fml"
    if start.startswith("{"):
        return "json"
    if sniff_thesis(text):
        return "thesis"
    if "[System]" in head or start.startswith("%"):
        return "matlab"
    if any(ln.startswith("FUNCTION_BLOCK") for ln in head):
        return "fcl"
    if any(ln.startswith("Engine:") for ln in head):
        return "fll"
    return None


def detect(text: str, suffix: str = "") -> str:
    """Which reader reads a file: its suffix when one format owns it, the content where a suffix is shared
    (``.fis``: MATLAB or the thesis notation) or missing, and the spec YAML when nothing else fits."""
    suffix = suffix.lower()
    if suffix and not suffix.startswith("."):
        suffix = "." + suffix
    owners = [e.name for e in ENTRIES if e.importable and suffix in e.suffixes]
    if len(owners) == 1:
        return owners[0]
    seen = _sniff(text)
    if owners:
        return seen if seen in owners else owners[0]
    return seen or "yaml"


def read(text: str, suffix: str = "", source: str = "<string>") -> tuple[FisSpec, str]:
    """Detect the format of a file's text and read it: ``(spec, format name)``."""
    fmt = detect(text, suffix)
    return import_text(text, fmt, source), fmt


def __getattr__(name: str) -> Any:
    if name == "normalize":  # imported on first use: it needs the spec models
        from gfstool.formats._common import normalize

        return normalize
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


__all__ = ["FORMATS", "ENTRIES", "FormatEntry", "IMPORTABLE", "EXPORT_ONLY", "entry", "suggest_format", "export", "import_text",
           "detect", "read", "suffix_of", "sniff_thesis", "normalize"]
