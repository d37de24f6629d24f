"""``--set PATH=VALUE`` overrides of a spec's raw data, and the check that they name existing keys.

``apply_overrides(data, items, lines)`` sets each value on a deep copy of the data (the value is read as
YAML). With a ``LineMap`` it records where each value came from, so that a validation error there names the
``--set`` item, and which keys an item added. A key that a mapping of the file does not have is accepted
only where the schema has it: a misspelled model field fails validation (``unknown key``), and after a
successful validation ``check_created_keys`` rejects a new key in a free-form mapping such as
``plant.params`` (whose valid keys are the ones the file has), naming the closest existing key.
"""

from __future__ import annotations

import copy
import typing
from typing import Any

from pydantic import BaseModel, ValidationError

from gfstool.errors import SpecError
from gfstool.spec.wording import closest
from gfstool.spec.yamlload import LineMap, PathKey, loads_yaml

#: a key no spec names: a mapping that accepts it in place of a new key checks no key names
_PROBE = "zz_gfstool_probe_key"


def parse_override(item: str) -> tuple[list[str | int], Any]:
    """'plant.params.m1=4' -> (['plant', 'params', 'm1'], 4). The value is read as YAML (numbers, lists...)."""
    if "=" not in item:
        raise SpecError(f"--set {item!r}: expected PATH=VALUE, e.g. plant.params.m1=4")
    path_text, value_text = item.split("=", 1)
    path_text = path_text.strip()
    if not path_text or any(not p for p in path_text.split(".")):
        raise SpecError(f"--set {item!r}: empty field name in {path_text!r}")
    path: list[str | int] = [int(p) if p.lstrip("-").isdigit() else p for p in path_text.split(".")]
    value, _ = loads_yaml(value_text if value_text.strip() else '""', f"--set {path_text}")
    return path, value


def apply_overrides(data: dict[str, Any], overrides: list[str], lines: LineMap | None = None) -> dict[str, Any]:
    """A deep copy of ``data`` with each ``PATH=VALUE`` set; intermediate mappings are created.

    With ``lines``, ``lines.origins`` and ``lines.created`` record the items (see ``LineMap``)."""
    data = copy.deepcopy(data)
    for item in overrides:
        path, value = parse_override(item)
        label = f"--set {item}"
        node: Any = data
        created: PathKey | None = None
        for i, key in enumerate(path):
            last = i == len(path) - 1
            where = ".".join(map(str, path[:i]))
            if isinstance(node, list):
                if not isinstance(key, int) or not -len(node) <= key < len(node):
                    raise SpecError(f"{label}: {where or '<root>'} is a list of {len(node)}: no item {key}")
            elif isinstance(node, dict):
                if key not in node:
                    created = created or tuple(path[:i + 1])
                    if not last:
                        node[key] = {}
            else:
                raise SpecError(f"{label}: {where} is a value, not a section")
            if last:
                node[key] = value
            else:
                node = node[key]
        if lines is not None:
            lines.origins[tuple(path)] = label
            if created is not None:
                lines.origins[created] = label
                lines.created[created] = label
    return data


def check_created_keys(model: type[BaseModel], obj: BaseModel, data: Any, lines: LineMap,
                       prefix: tuple[Any, ...] = ()) -> None:
    """After ``data`` validated into ``obj``: a key a ``--set`` item added to a free-form mapping (a
    ``dict[str, X]`` field whose keys the model does not check) is an error naming the closest key there."""
    for path, label in lines.created.items():
        if tuple(path[:len(prefix)]) != tuple(prefix) or len(path) <= len(prefix):
            continue
        rel = tuple(path[len(prefix):])
        parent = _free_mapping(obj, rel[:-1])
        if parent is None or not _accepts_any_key(model, data, rel):
            continue
        key = rel[-1]
        others = [k for k in parent if k != key and tuple(path[:-1]) + (k,) not in lines.created]
        hit = closest(str(key), others)
        where = ".".join(str(p) for p in path[:-1])
        hint = f" (did you mean {where}.{hit}?)" if hit else (f" ({where} has {', '.join(map(str, others))})"
                                                             if others else f" ({where} is empty in the file)")
        raise SpecError(f"{label}: unknown key {key!r}{hint}")


def _free_mapping(obj: Any, path: tuple[Any, ...]) -> dict[str, Any] | None:
    """The validated mapping at ``path`` below ``obj`` if it is a typed ``dict`` field (not a model, not a
    raw ``dict[str, Any]`` section that another model validates later), else None."""
    node: Any = obj
    ann: Any = type(obj)
    for part in path:
        if isinstance(node, BaseModel):
            hit = [(n, f) for n, f in type(node).model_fields.items() if part in (n, f.alias)]
            if not hit:
                return None
            name, f = hit[0]
            node, ann = getattr(node, name), f.annotation
        elif isinstance(node, dict) and part in node:
            node, ann = node[part], _value_type(ann)
        elif isinstance(node, (list, tuple)) and isinstance(part, int) and -len(node) <= part < len(node):
            node, ann = node[part], Any
        else:
            return None
        if ann is Any:
            return None
    if not isinstance(node, dict) or _value_type(ann) is Any:
        return None
    return node


def _value_type(ann: Any) -> Any:
    """``V`` of a ``dict[K, V]`` annotation (inside Optional/Annotated), else Any."""
    stack = [ann]
    while stack:
        tp = stack.pop()
        if typing.get_origin(tp) is typing.Annotated:
            stack.append(typing.get_args(tp)[0])
            continue
        if typing.get_origin(tp) is dict:
            args = typing.get_args(tp)
            return args[1] if len(args) == 2 else Any
        stack.extend(a for a in typing.get_args(tp) if a is not type(None))
    return Any


def _accepts_any_key(model: type[BaseModel], data: Any, rel: tuple[Any, ...]) -> bool:
    """Does ``model`` still validate ``data`` with the key at ``rel`` renamed to a key no spec names?"""
    probe = copy.deepcopy(data)
    node = probe
    for part in rel[:-1]:
        node = node[part]
    node[_PROBE] = node.pop(rel[-1])
    try:
        model.model_validate(probe)
    except ValidationError:
        return False
    return True
