"""Names as users wrote them: a display ``label`` beside the identifier ``name`` that rules and kernels use.

Readers hand ``assign`` the names exactly as a file wrote them; ``assign`` derives a valid, unique identifier
for each (the way fuzzylite's ``Op::validName`` does: keep ``_``, ``.`` and ASCII letters and digits, drop the
rest, ``unnamed`` when nothing is left; then gfstool's own rules: ``.`` becomes ``_``, a leading digit gets a
``_`` prefix, the reserved words ``any none not`` get a ``_`` suffix, a clash in its scope gets ``_2``,
``_3`` ...) and keeps the written text as ``label`` when it differs from the identifier.

Writers call ``export_names`` with their format's ``writable`` test: each name is written as its label
(else its identifier, else a format-safe identifier), and the ``gfstool:`` comment carries, keyed by
position, every identifier the reader's derivation would not reproduce (``names=``) and every label that
could not be written (``labels=``). So import -> export -> import is the identity in every format.

Paths: ``""`` is the FIS, ``i<k>`` / ``o<k>`` the k-th input / output, ``i<k>.<j>`` its j-th term.
"""

from __future__ import annotations

import copy
import json
import re
import warnings
from typing import Any, Callable, Iterator
from urllib.parse import quote, unquote

from gfstool.errors import ParseError
from gfstool.spec.fis import RESERVED_TERMS, FisSpec

_IDENT = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$")


class FormatWarning(UserWarning):
    """A reader kept something it had to change (e.g. a duplicated term name); the CLI prints it."""


def is_ident(text: str) -> bool:
    """True for a gfstool identifier (letters, digits, ``_``, not starting with a digit)."""
    return bool(_IDENT.match(text))


def valid_name(text: str) -> str:
    """fuzzylite's ``Op::validName`` (chars ``_ . [A-Za-z0-9]`` kept) made a gfstool identifier."""
    if not text.strip():
        return "unnamed"
    kept = "".join(c for c in text if c in "_." or (c.isascii() and c.isalnum())).replace(".", "_")
    if not kept:
        return "unnamed"
    return "_" + kept if kept[0].isdigit() else kept


def _unique(base: str, taken: set[str], reserved: tuple[str, ...] = ()) -> str:
    if base.lower() in reserved:
        base += "_"
    cand, k = base, 2
    while cand.lower() in taken:
        cand, k = f"{base}_{k}", k + 1
    taken.add(cand.lower())
    return cand


def _slots(data: dict[str, Any]) -> Iterator[tuple[str, dict[str, Any], str]]:
    """(path, the dict holding the name, scope key) for every name in raw spec data."""
    yield "", data, "fis"
    for kind in ("inputs", "outputs"):
        for k, v in enumerate(data.get(kind, [])):
            yield f"{kind[0]}{k}", v, "vars"
            for j, t in enumerate(v.get("terms", [])):
                yield f"{kind[0]}{k}.{j}", t, f"{kind[0]}{k}"


def assign(data: dict[str, Any], source: str, overrides: dict[str, Any] | None = None) -> None:
    """Give every name in raw spec data (names as written) a unique identifier and a label, in place.

    Rules given as ``{"if": {var: term}, "then": ...}`` with written names are rewritten to the identifiers
    (a duplicated written name refers to its first holder, as fuzzylite's ``getTerm``). ``overrides`` (from
    the ``gfstool:`` comment) is ``{"names": {path: ident}, "labels": {path: label | None}}``. A duplicated
    term name is kept as the label of a disambiguated identifier with a FormatWarning."""
    overrides = overrides or {}
    forced, labels = overrides.get("names", {}), overrides.get("labels", {})
    taken: dict[str, set[str]] = {}
    written_to_ident: dict[str, dict[str, str]] = {}
    var_of: dict[str, str] = {}
    slots = list(_slots(data))
    for path, _, scope in slots:  # forced identifiers first, so that no derived one takes them
        if path in forced:
            seen = taken.setdefault(scope, set())
            new = forced[path]
            if not isinstance(new, str) or not is_ident(new) or new.lower() in seen:
                raise ParseError(f"{source}: the gfstool comment names {path!r} {new!r}, which is not a free identifier")
            seen.add(new.lower())
    for path, holder, scope in slots:
        written = holder.get("name")
        if not isinstance(written, str):
            written = "fis" if path == "" else ""
        reserved = RESERVED_TERMS if "." in path else ()
        seen = taken.setdefault(scope, set())
        if path in forced:
            new = forced[path]
        else:
            base = valid_name(written)
            new = _unique(base, seen, reserved)
            if "." in path and base.lower() not in reserved and new != base:
                dup = written in written_to_ident.get(scope, {})
                what = "duplicated term name" if dup else "term name"
                warnings.warn(f"{source}: {what} {written!r} of {var_of.get(scope, scope)} kept as the label of "
                              f"term {new!r}", FormatWarning, stacklevel=2)
        written_to_ident.setdefault(scope, {}).setdefault(written, new)
        if scope == "vars":
            var_of[path] = new
        label = labels[path] if path in labels else (written if written != new else None)
        holder["name"] = new
        if label is not None:
            holder["label"] = label
        else:
            holder.pop("label", None)
    var_map = written_to_ident.get("vars", {})
    scope_of = {}
    for kind in ("inputs", "outputs"):
        for k, v in enumerate(data.get(kind, [])):
            scope_of[v["name"]] = f"{kind[0]}{k}"
    rules = data.get("rules")
    if isinstance(rules, list):
        for rule in rules:
            if not isinstance(rule, dict):
                continue
            for side in ("if", "then"):
                if side not in rule:
                    continue
                new_side = {}
                for var, term in rule[side].items():
                    v = var_map.get(var, var)
                    terms = written_to_ident.get(scope_of.get(v, ""), {})
                    if isinstance(term, str) and term in terms:  # a written name, even "any" or "not x"
                        new_side[v] = terms[term]
                    elif not isinstance(term, str) or term == "any":
                        new_side[v] = term
                    elif side == "if" and term.startswith("not ") and term[4:] in terms:
                        new_side[v] = "not " + terms[term[4:]]
                    elif " " in term and term.rsplit(" ", 1)[1] in terms:  # hedges before a written name
                        head, last = term.rsplit(" ", 1)
                        new_side[v] = f"{head} {terms[last]}"
                    else:
                        new_side[v] = term  # unknown: validation names it
                rule[side] = new_side


def display(obj: Any) -> str:
    """The name to show a user: the label when there is one, else the identifier."""
    return obj.label if getattr(obj, "label", None) is not None else obj.name


def _spec_slots(spec: FisSpec) -> Iterator[tuple[str, Any, str]]:
    yield "", spec, "fis"
    for kind, variables in (("i", spec.inputs), ("o", spec.outputs)):
        for k, v in enumerate(variables):
            yield f"{kind}{k}", v, "vars"
            for j, t in enumerate(v.terms):
                yield f"{kind}{k}.{j}", t, f"{kind}{k}"


def export_names(spec: FisSpec, writable: Callable[[str, str], bool],
                 unique: bool = True) -> tuple[dict[str, str], list[str]]:
    """The text to write for every name of ``spec`` (by path) and the ``gfstool:`` items that restore the
    rest. ``writable(text, path)`` says whether the format can hold ``text`` as the name at ``path``; written names are unique
    in their scope (case-insensitively) unless ``unique`` is false (a format whose rules refer to terms by
    position, as MATLAB's, writes a duplicated name back as it was)."""
    out: dict[str, str] = {}
    taken: dict[str, set[str]] = {}
    for path, obj, scope in _spec_slots(spec):
        seen = taken.setdefault(scope, set())
        cands = [display(obj), obj.name]
        w = next((c for c in cands if writable(c, path) and (not unique or c.lower() not in seen)), None)
        if w is None:
            base, k = obj.name + "_", 2
            w = base
            while not writable(w, path) or w.lower() in seen:
                w, k = f"{base}{k}", k + 1
        seen.add(w.lower())
        out[path] = w
    # what a reader derives from the written names, to record only the differences
    data: dict[str, Any] = {"name": out[""], "inputs": [], "outputs": []}
    for kind, variables in (("inputs", spec.inputs), ("outputs", spec.outputs)):
        for k, v in enumerate(variables):
            data[kind].append({"name": out[f"{kind[0]}{k}"],
                               "terms": [{"name": out[f"{kind[0]}{k}.{j}"]} for j in range(len(v.terms))]})
    names: dict[str, str] = {}
    labels: dict[str, str | None] = {}
    while True:  # a forced identifier takes its place in the scope, which can move the others: repeat
        trial = copy.deepcopy(data)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", FormatWarning)
            assign(trial, "<export>", {"names": names})
        derived = {path: holder for path, holder, _ in _slots(trial)}
        missing = {path: obj.name for path, obj, _ in _spec_slots(spec) if derived[path]["name"] != obj.name}
        if not missing:
            break
        names.update(missing)
    for path, obj, _ in _spec_slots(spec):
        if derived[path].get("label") != obj.label:
            labels[path] = obj.label
    items = []
    if names:
        items.append("names=" + _encode(names))
    if labels:
        items.append("labels=" + _encode(labels))
    return out, items


def _encode(obj: Any) -> str:
    """JSON, percent-encoded so that it has no space, quote, ``-`` or comment delimiter of any format."""
    return quote(json.dumps(obj, ensure_ascii=False, separators=(",", ":")), safe="").replace("-", "%2D")


def decode(value: str, source: str, line: int, key: str) -> dict[str, Any]:
    try:
        obj = json.loads(unquote(value))
    except ValueError:
        obj = None
    if not isinstance(obj, dict) or not all(isinstance(v, (str, type(None))) for v in obj.values()):
        raise ParseError(f"{source}:{line}: the gfstool comment's {key}= is not an encoded name map")
    return obj


__all__ = ["FormatWarning", "assign", "display", "export_names", "is_ident", "valid_name", "decode"]
