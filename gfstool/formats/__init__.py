"""Interchange formats of a FIS: one module per format with ``to_string(spec, **opts) -> str`` and (where the
format can be read) ``from_string(text, source="<string>") -> FisSpec``. See docs/formats.md.

``FORMATS`` maps a format name to its module; every module declares ``NAME``, ``SUFFIXES``, ``IMPORTABLE``
and ``DESCRIPTION``. ``c`` and ``python`` are export-only (generated code cannot be read back).
The thesis notation (``gfstool.formats.thesis``) is handled by the CLI itself and is not in this registry.
"""

from __future__ import annotations

from types import ModuleType

from gfstool.errors import SpecError
from gfstool.formats import ccode, fcl, fll, fml, jsonspec, matlab, pycode
from gfstool.formats._common import normalize
from gfstool.spec.fis import FisSpec

FORMATS: dict[str, ModuleType] = {
    m.NAME: m for m in (matlab, fll, fcl, fml, jsonspec, ccode, pycode)
}

#: formats that ``import_text`` reads
IMPORTABLE = tuple(name for name, m in FORMATS.items() if m.IMPORTABLE)
#: formats that are written only
EXPORT_ONLY = tuple(name for name, m in FORMATS.items() if not m.IMPORTABLE)


def _module(fmt: str) -> ModuleType:
    try:
        return FORMATS[fmt.lower()]
    except KeyError:
        raise SpecError(f"unknown format {fmt!r}; known formats: {', '.join(FORMATS)}") from None


def export(spec: FisSpec, fmt: str, **opts) -> str:
    """Write ``spec`` in format ``fmt``. Options are format-specific (``fcl``: ``dialect='iec'|'fuzzylite'``;
    ``c``: ``name``). Raises ExportError when the format cannot express a feature of ``spec``."""
    return _module(fmt).to_string(spec, **opts)


def import_text(text: str, fmt: str, source: str = "<string>") -> FisSpec:
    """Read a FIS written in ``fmt``; ParseError names ``source:line`` on bad input."""
    mod = _module(fmt)
    if not mod.IMPORTABLE:
        raise SpecError(f"{source}: format {mod.NAME!r} is export-only (generated code cannot be read back); "
                        f"importable formats: {', '.join(IMPORTABLE)}")
    return mod.from_string(text, source=source)


def suffix_of(fmt: str) -> str:
    """The usual file suffix of a format, e.g. ``.fis``."""
    return _module(fmt).SUFFIXES[0]


def detect(text: str, suffix: str = "") -> str | None:
    """The format of a file from its suffix, else from its content; None when it is none of these formats
    (e.g. YAML or the thesis notation, which the caller handles)."""
    suffix = suffix.lower()
    if suffix and not suffix.startswith("."):
        suffix = "." + suffix
    if suffix != ".xml":
        for name, mod in FORMATS.items():
            if suffix in mod.SUFFIXES:
                return name
    head = "\n".join(ln.strip() for ln in text.lstrip().splitlines()[:50])
    start = text.lstrip()
    if start.startswith("<") and ("fuzzySystem" in text):
        return "fml"
    if start.startswith("{"):
        return "json"
    if "[System]" in head:
        return "matlab"
    if "FUNCTION_BLOCK" in head:
        return "fcl"
    if any(ln.startswith("Engine:") for ln in head.splitlines()):
        return "fll"
    return None


__all__ = ["FORMATS", "IMPORTABLE", "EXPORT_ONLY", "export", "import_text", "detect", "suffix_of", "normalize"]
