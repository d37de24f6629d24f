"""JSON: the FisSpec itself (``model_dump`` with the YAML key names), exact in both directions.

``from_string`` reads the same structure as the YAML spec (a bare FIS or one under ``fis:``); JSON is
parsed by the YAML loader (JSON is YAML 1.2) so that validation errors name the line of the field.
"""

from __future__ import annotations

import json

import yaml

from gfstool.errors import ParseError, SpecError
from gfstool.spec.base import validate
from gfstool.spec.fis import FisSpec
from gfstool.spec.yamlload import LineMap, loads_yaml

NAME = "json"
SUFFIXES = (".json",)
IMPORTABLE = True
DESCRIPTION = "the FisSpec as JSON (exact)"


def to_string(spec: FisSpec, indent: int = 2) -> str:
    """The spec as JSON: every field, including defaults, with YAML key names (``and``, ``or``, ``if``)."""
    data = spec.model_dump(mode="json", by_alias=True)
    _drop_empty_labels(data)
    return json.dumps(data, indent=indent, ensure_ascii=False) + "\n"


def _drop_empty_labels(data: dict) -> None:
    """Leave out ``label: null`` (a name as the file wrote it only appears where there is one)."""
    for holder in [data] + [v for k in ("inputs", "outputs") for v in data[k]] + \
            [t for k in ("inputs", "outputs") for v in data[k] for t in v["terms"]]:
        if holder.get("label", 0) is None:
            del holder["label"]


def from_string(text: str, source: str = "<string>") -> FisSpec:
    """Read a FIS from JSON. Syntax errors become ParseError naming ``source:line``; validation errors
    name the line of the field (the YAML loader maps the lines; the values are json's, exact for any
    unicode, which YAML's escapes are not for astral characters)."""
    try:
        data = json.loads(text)
    except json.JSONDecodeError as exc:
        raise ParseError(f"{source}:{exc.lineno}: JSON syntax error: {exc.msg} (column {exc.colno})") from None
    except RecursionError:
        raise ParseError(f"{source}: JSON nested too deeply (more levels than the parser's recursion limit "
                         "allows)") from None
    try:
        _, lines = loads_yaml(text, source)
    except (SpecError, yaml.YAMLError):  # e.g. a character YAML does not allow in a stream: errors then name no line
        lines = LineMap(source)
    if isinstance(data, dict) and "fis" in data and "inputs" not in data:
        return validate(FisSpec, data["fis"], lines, ("fis",))
    if not isinstance(data, dict):
        raise ParseError(f"{source}:1: expected a JSON object with the FIS fields (name, inputs, outputs, rules)")
    return validate(FisSpec, data, lines)


__all__ = ["NAME", "SUFFIXES", "IMPORTABLE", "DESCRIPTION", "to_string", "from_string"]
