"""Every format a FIS is read from or written to, in one registry: one module per format with
``to_string(spec, **opts) -> str`` and (where the format can be read) ``from_string(text, source) -> FisSpec``.
See docs/formats.md.

``FORMATS`` maps a format name to its module; every module declares ``NAME``, ``SUFFIXES``, ``IMPORTABLE``
and ``DESCRIPTION``. ``c`` and ``python`` are export-only (generated code cannot be read back). The spec
YAML (``yaml``) and the thesis notation (``thesis``) are formats like the others, and ``detect`` is the one
place that decides which reader reads a file.
"""

from __future__ import annotations

from types import ModuleType

from gfstool.errors import SpecError
from gfstool.formats import ccode, fcl, fll, fml, jsonspec, matlab, pycode, thesis, yamlspec
from gfstool.formats._common import normalize
from gfstool.spec.fis import FisSpec

FORMATS: dict[str, ModuleType] = {
    m.NAME: m for m in (matlab, fll, fcl, fml, jsonspec, yamlspec, thesis, ccode, pycode)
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
    ``c``: ``name``; ``thesis``: ``bare``). Raises ExportError when the format cannot express ``spec``."""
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


def _sniff(text: str) -> str | None:
    """The format a text's content shows, None when it shows none."""
    start = text.lstrip()
    head = [ln.strip() for ln in start.splitlines()[:50]]
    if start.startswith("<"):
        return "fml"
    if start.startswith("{"):
        return "json"
    if thesis.sniff(text):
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
    owners = [name for name, mod in FORMATS.items() if mod.IMPORTABLE and suffix in mod.SUFFIXES]
    seen = _sniff(text)
    if len(owners) == 1:
        return owners[0]
    if owners:
        return seen if seen in owners else owners[0]
    return seen or "yaml"


def read(text: str, suffix: str = "", source: str = "<string>") -> tuple[FisSpec, str]:
    """Detect the format of a file's text and read it: ``(spec, format name)``."""
    fmt = detect(text, suffix)
    return import_text(text, fmt, source), fmt


__all__ = ["FORMATS", "IMPORTABLE", "EXPORT_ONLY", "export", "import_text", "detect", "read", "suffix_of",
           "normalize"]
