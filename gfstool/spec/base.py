"""Strict pydantic base model and conversion of validation errors to file:line messages."""

from __future__ import annotations

import json
import re
from typing import Any, TypeVar

from pydantic import BaseModel, ConfigDict, ValidationError

from gfstool.errors import SpecError
from gfstool.spec import wording
from gfstool.spec.yamlload import LineMap

M = TypeVar("M", bound=BaseModel)


class StrictModel(BaseModel):
    """Unknown keys are errors; models are immutable once validated."""

    model_config = ConfigDict(extra="forbid", frozen=True, populate_by_name=True)


def format_loc(loc: tuple[Any, ...]) -> str:
    """('inputs', 0, 'terms', 2, 'points') -> 'inputs[0].terms[2].points'."""
    out = ""
    for part in loc:
        if isinstance(part, int):
            out += f"[{part}]"
        else:
            text = str(part)
            # a key "a\nb" stays on one line, and a blank or space-padded key shows its quotes
            plain = text.isprintable() and text and text.strip() == text
            out += ("." if out else "") + (text if plain else repr(text))
    return out or "<root>"


_PATH_MARK = re.compile(r"^@@(.*?)@@ ?")


def field_error(path: tuple[Any, ...], msg: str) -> ValueError:
    """A ValueError for a model validator that names a field path below the model being validated.

    Pydantic reports errors raised in a model validator at the model's own location; the marker lets
    ``validation_error_to_spec_error`` extend the location so that the YAML line of the field is named.
    """
    return ValueError(f"@@{json.dumps(list(path))}@@ {msg}")


_MISSING = object()


_SENTINEL = "\x00end"


def _data_loc(loc: tuple[Any, ...], data: Any = _MISSING) -> tuple[Any, ...]:
    """The error location as a path into the data: pydantic inserts union tags (discriminator values such as
    ``gain``, callable tags such as ``[grid]``, member names of plain unions) and ``function-after`` markers
    into ``loc``; drop them. With ``data`` (the validated input) a part that is not a key of the mapping it
    would index is a tag (unless it is the last part: a missing field); without it, the markers alone."""
    out: list[Any] = []
    node = data
    for i, p in enumerate(loc):
        if isinstance(p, str) and ("[" in p or p.startswith("function-")):
            continue
        if node is _MISSING:
            out.append(p)
            continue
        if isinstance(node, dict):
            if p in node:
                node = node[p]
                out.append(p)
            elif i == len(loc) - 1:
                out.append(p)
                node = _MISSING
            # else: a union tag, not a key of the data
            continue
        if isinstance(node, (list, tuple)) and isinstance(p, int) and -len(node) <= p < len(node):
            node = node[p]
            out.append(p)
            continue
        if isinstance(p, str) and not isinstance(node, (list, tuple)):
            continue  # a scalar has no keys: a plain union's member name (e.g. 'float')
        out.append(p)
        node = _MISSING
    return tuple(out)


def validation_error_to_spec_error(
    exc: ValidationError, lines: LineMap | None, prefix: tuple[Any, ...] = (), data: Any = _MISSING,
    model: Any = None,
) -> SpecError:
    """One SpecError whose message has one ``file:line: path: msg`` line per pydantic error, in gfstool's
    words (``unknown key 'x' (did you mean 'y'?)``, never pydantic's). A field set by ``--set`` is named by
    the ``--set`` item instead of a file line.

    ``data``: the input that was validated, so that union tags can be told from keys (see ``_data_loc``);
    ``model``: the validated type, for the names a misspelled key is compared with."""
    msgs = []
    for err in exc.errors(include_url=False):
        msg = err["msg"]
        if msg.startswith("Value error, "):
            msg = msg[len("Value error, "):]
        mark = _PATH_MARK.match(msg)
        if mark:
            # raised by a model validator about a field below it: the model's own location is not a missing
            # field, so a trailing union tag there is dropped too (the sentinel keeps it from being last)
            loc = prefix + _data_loc(tuple(err["loc"]) + (_SENTINEL,), data)[:-1] + tuple(json.loads(mark.group(1)))
            msg = msg[mark.end():]
        else:
            loc = prefix + _data_loc(tuple(err["loc"]), data)
            if err["type"] in ("union_tag_invalid", "union_tag_not_found"):
                loc = loc + (str(err["ctx"]["discriminator"]).strip("'"),)
        origin = lines.origin_of(loc) if lines is not None else None
        if err["type"] != "value_error":
            fields = _fields_at(model, tuple(err["loc"])[:-1]) if err["type"] == "extra_forbidden" else ()
            path = loc[:-1] if origin is not None else None
            msg = wording.message(err, _node_at(data, loc[len(prefix):-1]), fields, path)
        where = origin[1] if origin is not None else (lines.where(loc) if lines is not None else "<input>")
        msgs.append(f"{where}: {format_loc(loc)}: {msg}")
    return SpecError("\n".join(msgs))


def _node_at(data: Any, path: tuple[Any, ...]) -> Any:
    """The part of ``data`` at ``path`` (None where the path leaves the data)."""
    node = data
    for p in path:
        if isinstance(node, dict) and p in node:
            node = node[p]
        elif isinstance(node, (list, tuple)) and isinstance(p, int) and -len(node) <= p < len(node):
            node = node[p]
        else:
            return None
    return node


def _fields_at(model: Any, raw_loc: tuple[Any, ...]) -> list[str]:
    """Key names (aliases) of the models that the value at pydantic location ``raw_loc`` below ``model`` can
    be: what a misspelled key there is compared with."""
    names: list[str] = []
    for m in wording.models_at(model, raw_loc):
        for name, f in m.model_fields.items():
            key = f.alias or name
            if key not in names:
                names.append(key)
    return names


def validate(model: type[M], data: Any, lines: LineMap | None = None, prefix: tuple[Any, ...] = ()) -> M:
    """Validate ``data`` into ``model``; errors name file, line and field path."""
    try:
        obj = model.model_validate(data)
    except ValidationError as exc:
        raise validation_error_to_spec_error(exc, lines, prefix, data, model) from None
    if lines is not None and lines.created:
        from gfstool.spec.overrides import check_created_keys

        check_created_keys(model, obj, data, lines, prefix)
    return obj
