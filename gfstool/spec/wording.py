"""gfstool's words for pydantic's validation errors, and the closest-name suggestions.

``message(err, parent, fields, path)`` turns one pydantic error dict into the text a user reads:
``unknown key 'defuzzfication' (did you mean 'defuzzification'?)`` instead of ``Extra inputs are not
permitted``, ``unknown value 'trinagle' (did you mean 'tri'?); expected 'tri', 'trap', ...`` instead of
``Input should be ...``. ``models_at(model, loc)`` finds the pydantic models a location can hold, so a
misspelled key is compared with the keys that are valid there.
"""

from __future__ import annotations

import difflib
import re
import typing
from typing import Any, Iterable, Sequence

from pydantic import BaseModel

_QUOTED = re.compile(r"'((?:[^'\\]|\\.)*)'")


def closest(word: str, candidates: Iterable[Any]) -> str | None:
    """The candidate nearest to ``word`` (difflib ratio >= 0.6, or equal ignoring case), else None."""
    names = [str(c) for c in candidates]
    for c in names:
        if c.lower() == str(word).lower():
            return c
    hits = difflib.get_close_matches(str(word), names, n=1, cutoff=0.6)
    if not hits:  # case-insensitive second try ('CENTROID' vs 'centroid' is caught above; 'Centriod' here)
        low = {c.lower(): c for c in names}
        hits = [low[h] for h in difflib.get_close_matches(str(word).lower(), list(low), n=1, cutoff=0.6)]
    if not hits:  # an abbreviation or its spelled-out form: 'trinagle' -> 'tri', 'gaussian' -> 'gauss'
        w = str(word).lower()
        hits = sorted((c for c in names if len(c) >= 3 and len(w) >= 3
                       and (w.startswith(c.lower()) or c.lower().startswith(w))), key=len, reverse=True)
    return hits[0] if hits else None


def did_you_mean(word: str, candidates: Iterable[Any], path: Sequence[Any] | None = None) -> str:
    """`` (did you mean 'x'?)`` or ``''``; with ``path`` the suggestion is the dotted path ``a.b.x``."""
    hit = closest(word, candidates)
    if hit is None:
        return ""
    if path is not None:
        return f" (did you mean {'.'.join(str(p) for p in (*path, hit))}?)"
    return f" (did you mean {hit!r}?)"


def _short(value: Any) -> str:
    text = repr(value)
    return text if len(text) <= 40 else text[:37] + "..."


def _or_list(expected: str) -> list[str]:
    """pydantic's ``"'a', 'b' or 'c'"`` -> ['a', 'b', 'c']."""
    return [m.group(1) for m in _QUOTED.finditer(expected)]


def message(err: dict[str, Any], parent: Any, fields: Sequence[str], path: Sequence[Any] | None) -> str:
    """The text for one pydantic error ``err``.

    ``parent``: the mapping that holds the offending value (to prefer names not yet used there);
    ``fields``: the valid keys at that place; ``path``: the field path of ``parent`` when suggestions
    should be whole paths (a ``--set`` item), else None."""
    kind = err["type"]
    ctx = err.get("ctx") or {}
    value = err.get("input")
    loc = err.get("loc") or ("",)
    if kind == "extra_forbidden":
        key = str(loc[-1])
        present = set(parent) if isinstance(parent, dict) else set()
        unused = [f for f in fields if f not in present]
        hint = did_you_mean(key, unused, path) or did_you_mean(key, fields, path)
        if not hint and fields:
            hint = f" (valid keys: {', '.join(fields)})"
        return f"unknown key {key!r}{hint}"
    if kind in ("literal_error", "enum"):
        expected = str(ctx.get("expected", ""))
        if isinstance(value, str):
            return f"unknown value {value!r}{did_you_mean(value, _or_list(expected))}; expected {expected}"
        return f"expected {expected}, got {_short(value)}"
    if kind == "union_tag_invalid":
        tag, expected = str(ctx.get("tag")), _or_list(str(ctx.get("expected_tags", "")))
        name = str(ctx.get("discriminator", "type")).strip("'")
        listed = ", ".join(repr(e) for e in expected)
        return f"unknown {name} {tag!r}{did_you_mean(tag, expected)}; expected one of {listed}"
    if kind == "union_tag_not_found":
        return f"missing key {str(ctx.get('discriminator', 'type')).strip(chr(39))!r}"
    if kind == "missing":
        return f"missing required key {str(loc[-1])!r}"
    simple = {
        "int_parsing": "expected an integer", "int_type": "expected an integer",
        "int_from_float": "expected an integer", "float_parsing": "expected a number",
        "float_type": "expected a number", "bool_parsing": "expected true or false",
        "bool_type": "expected true or false", "string_type": "expected a string",
        "list_type": "expected a list", "tuple_type": "expected a list", "set_type": "expected a list",
        "dict_type": "expected a mapping", "model_type": "expected a mapping",
        "model_attributes_type": "expected a mapping", "finite_number": "expected a finite number",
    }
    if kind in simple:
        return f"{simple[kind]}, got {_short(value)}"
    if kind == "too_short":
        return f"needs at least {ctx.get('min_length')} item(s), got {ctx.get('actual_length')}"
    if kind == "too_long":
        return f"takes at most {ctx.get('max_length')} item(s), got {ctx.get('actual_length')}"
    bounds = {"greater_than": ("gt", "greater than"), "greater_than_equal": ("ge", "greater than or equal to"),
              "less_than": ("lt", "less than"), "less_than_equal": ("le", "less than or equal to")}
    if kind in bounds:
        key, words = bounds[kind]
        return f"must be {words} {ctx.get(key)}, got {_short(value)}"
    return str(err.get("msg", kind))


# ------------------------------------------------------------------ the models a location can hold
def _strip(tp: Any) -> Any:
    while typing.get_origin(tp) is typing.Annotated:
        tp = typing.get_args(tp)[0]
    return tp


def _members(tp: Any) -> list[Any]:
    """Union members (flattened, Annotated kept so that Tag metadata stays readable), or [tp]."""
    tp2 = _strip(tp)
    origin = typing.get_origin(tp2)
    if origin is typing.Union or (origin is not None and getattr(origin, "__name__", "") == "UnionType"):
        out: list[Any] = []
        for a in typing.get_args(tp2):
            out.extend(_members(a))
        return out
    return [tp]


def _is_model(tp: Any) -> bool:
    return isinstance(tp, type) and issubclass(tp, BaseModel)


def _tag_of(member: Any, part: Any) -> bool:
    """Is ``part`` the union tag pydantic writes into an error location for ``member``?"""
    if typing.get_origin(member) is typing.Annotated:
        if any(getattr(m, "tag", None) == part for m in typing.get_args(member)[1:]):
            return True
    tp = _strip(member)
    if _is_model(tp):
        if tp.__name__ == part:
            return True
        for f in tp.model_fields.values():  # a discriminator value
            if typing.get_origin(f.annotation) is typing.Literal and part in typing.get_args(f.annotation):
                return True
        return False
    return getattr(tp, "__name__", None) == part or str(tp) == part


def models_at(tp: Any, loc: Sequence[Any]) -> list[type[BaseModel]]:
    """The pydantic model classes that the value at raw pydantic location ``loc`` (union tags included)
    below the type ``tp`` can be; [] where that is unknown."""
    if tp is None:
        return []
    members = _members(tp)
    if not loc:
        return [_strip(m) for m in members if _is_model(_strip(m))]
    part, rest = loc[0], tuple(loc[1:])
    if isinstance(part, str) and part.startswith("function-"):
        return models_at(tp, rest)
    if len(members) > 1:
        tagged = [m for m in members if _tag_of(m, part)]
        if tagged:
            return [c for m in tagged for c in models_at(m, rest)]
    out: list[type[BaseModel]] = []
    for m in members:
        t = _strip(m)
        origin, args = typing.get_origin(t), typing.get_args(t)
        if _is_model(t):
            for name, f in t.model_fields.items():
                if part in (name, f.alias):
                    out.extend(models_at(f.annotation, rest))
        elif origin in (list, tuple, set, frozenset) and isinstance(part, int) and args:
            item = args[part] if origin is tuple and len(args) > part and args[-1] is not Ellipsis else args[0]
            out.extend(models_at(item, rest))
        elif origin is dict and len(args) == 2:
            out.extend(models_at(args[1], rest))
    return out
