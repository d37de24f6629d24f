"""Strict pydantic base model and conversion of validation errors to file:line messages."""

from __future__ import annotations

import json
import re
from typing import Any, TypeVar

from pydantic import BaseModel, ConfigDict, ValidationError

from gfstool.errors import SpecError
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
            out += ("." if out else "") + str(part)
    return out or "<root>"


_PATH_MARK = re.compile(r"^@@(.*?)@@ ?")


def field_error(path: tuple[Any, ...], msg: str) -> ValueError:
    """A ValueError for a model validator that names a field path below the model being validated.

    Pydantic reports errors raised in a model validator at the model's own location; the marker lets
    ``validation_error_to_spec_error`` extend the location so that the YAML line of the field is named.
    """
    return ValueError(f"@@{json.dumps(list(path))}@@ {msg}")


def _data_loc(loc: tuple[Any, ...]) -> tuple[Any, ...]:
    # pydantic inserts discriminator tags and 'function-after' markers into loc; drop them so the
    # path matches the YAML data.
    return tuple(p for p in loc if not (isinstance(p, str) and ("[" in p or p.startswith("function-"))))


def validation_error_to_spec_error(
    exc: ValidationError, lines: LineMap | None, prefix: tuple[Any, ...] = ()
) -> SpecError:
    """One SpecError whose message has one ``file:line: path: msg`` line per pydantic error."""
    msgs = []
    for err in exc.errors(include_url=False):
        loc = prefix + _data_loc(tuple(err["loc"]))
        msg = err["msg"]
        if msg.startswith("Value error, "):
            msg = msg[len("Value error, "):]
        mark = _PATH_MARK.match(msg)
        if mark:
            loc = loc + tuple(json.loads(mark.group(1)))
            msg = msg[mark.end():]
        where = lines.where(loc) if lines is not None else "<input>"
        msgs.append(f"{where}: {format_loc(loc)}: {msg}")
    return SpecError("\n".join(msgs))


def validate(model: type[M], data: Any, lines: LineMap | None = None, prefix: tuple[Any, ...] = ()) -> M:
    """Validate ``data`` into ``model``; errors name file, line and field path."""
    try:
        return model.model_validate(data)
    except ValidationError as exc:
        raise validation_error_to_spec_error(exc, lines, prefix) from None
