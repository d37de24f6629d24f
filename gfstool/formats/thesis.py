"""The thesis notation as a format (section 1.3): ``(a, b, c, d) (a, b, c) ... | (...) ... [r0, r1, ...]``, in a
``.fis`` file after optional ``#`` header lines holding names, ranges and operators. The grammar and its
parser live in ``gfstool.formats.notation``; this module is its entry in the registry."""

from __future__ import annotations

from typing import Any

from gfstool.formats import notation
from gfstool.formats import sniff_thesis as sniff  # noqa: F401 - detection is the registry's
from gfstool.errors import ExportError, ParseError
from gfstool.formats.notation import (  # noqa: F401 - the notation's public names, re-exported
    HEADER_MAGIC,
    format_number,
    grid_indices,
    header,
    read_header,
    to_file_text,
)
from gfstool.formats.notation import to_string as bare_string
from gfstool.formats.yamlspec import _grid_of
from gfstool.spec.fis import FisSpec, RuleGrid

NAME = "thesis"
SUFFIXES = (".fis",)  # shared with MATLAB's .fis: ``formats.detect`` decides by content
IMPORTABLE = True
DESCRIPTION = "the thesis notation (Mamdani, triangles and trapezoids, a full rule grid)"


def _labels(spec: FisSpec) -> dict[str, str]:
    """Display names by position (``names`` paths): ``""`` the FIS, ``i0`` an input, ``i0.1`` its term."""
    out = {"": spec.label} if spec.label is not None else {}
    for kind, variables in (("i", spec.inputs), ("o", spec.outputs)):
        for k, v in enumerate(variables):
            if v.label is not None:
                out[f"{kind}{k}"] = v.label
            out |= {f"{kind}{k}.{j}": t.label for j, t in enumerate(v.terms) if t.label is not None}
    return out


def to_string(spec: FisSpec, bare: bool = False, source_spec: str | None = None,
              extra: dict[str, Any] | None = None) -> str:
    """A ``.fis`` file in the notation (``#`` header, then the string); ``bare``: the string alone. Display
    names (labels) travel in the header's ``display`` mapping."""
    grid = _grid_of(spec)  # an explicit rule list that is a full grid is written as the grid
    if grid is not None:
        spec = spec.model_copy(update={"rules": RuleGrid(grid=grid)})
    try:
        if bare:
            return bare_string(spec) + "\n"
        labels = _labels(spec)
        return to_file_text(spec, source_spec, {**(extra or {}), **({"display": labels} if labels else {})})
    except ExportError as exc:
        raise ExportError(f"thesis: {exc}") from None


def from_string(text: str, source: str = "<string>") -> FisSpec:
    """Read the notation (``gfstool.formats.notation.from_string``) and apply the header's display names."""
    spec = notation.from_string(text, source)
    labels = read_header(text).get("display") or {}
    if not labels:
        return spec
    if not isinstance(labels, dict) or not all(isinstance(v, str) for v in labels.values()):
        raise ParseError(f"{source}: the header's display: must map positions to names")
    data = spec.model_dump(by_alias=True)
    for path, label in labels.items():
        kind, _, rest = str(path).partition(".")
        try:
            holder = data if kind == "" else data["inputs" if kind[0] == "i" else "outputs"][int(kind[1:])]
            if rest:
                holder = holder["terms"][int(rest)]
        except (IndexError, KeyError, ValueError):
            raise ParseError(f"{source}: the header's display: names no such place {path!r}") from None
        holder["label"] = label
    return FisSpec.model_validate(data)


__all__ = ["NAME", "SUFFIXES", "IMPORTABLE", "DESCRIPTION", "to_string", "from_string", "read_header", "sniff"]
