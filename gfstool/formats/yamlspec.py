"""The gfstool spec YAML as a format: a ``fis:`` section (or a bare FIS with ``inputs:``) in, a ``fis:`` section
with short-form terms and a rule grid where the rules are one out. Exact in both directions up to rule
layout (a list that is a full grid is written as the grid)."""

from __future__ import annotations

from typing import Any

from gfstool.errors import SpecError
from gfstool.spec.base import validate
from gfstool.spec.fis import FisSpec
from gfstool.spec.yamlload import loads_yaml

NAME = "yaml"
SUFFIXES = (".yaml", ".yml")
IMPORTABLE = True
DESCRIPTION = "gfstool spec YAML (a fis: section or a bare FIS)"


def from_string(text: str, source: str = "<string>") -> FisSpec:
    """The FIS of a spec YAML: its ``fis:`` section, or the whole document when it has ``inputs:``."""
    data, lines = loads_yaml(text, source)
    if isinstance(data, dict) and "fis" in data:
        return validate(FisSpec, data["fis"], lines, ("fis",))
    if isinstance(data, dict) and "inputs" in data:
        return validate(FisSpec, data, lines)
    raise SpecError(f"{source}: no FIS here: expected a 'fis:' section or a FIS with 'inputs:'")


def to_string(spec: FisSpec, comment: str | None = None) -> str:
    """``fis_to_yaml``: the spec as a ``fis:`` section."""
    return fis_to_yaml(spec, comment)


def _grid_of(spec: FisSpec) -> dict[str, list[str]] | None:
    """The rule grid an explicit rule list amounts to (every cell exactly once, all inputs, AND, weight 1, no
    NOT), as term names per output; None when the rules are not such a grid."""
    import itertools

    if not isinstance(spec.rules, list):
        return None
    names = [v.name for v in spec.inputs]
    cells: dict[tuple[str, ...], dict[str, str]] = {}
    for r in spec.rules:
        # the connective joins antecedents: a one-input rule's (or, as another tool wrote it) means nothing
        if (r.connective != "and" and len(r.if_) > 1) or r.weight != 1.0 or set(r.if_) != set(names):
            return None
        key = tuple(r.if_[n].strip() for n in names)
        if key in cells or any(" " in k or k.lower() == "any" for k in key) or any(" " in t.strip() for t in r.then.values()):
            return None
        cells[key] = dict(r.then)
    grid_keys = list(itertools.product(*[v.labels for v in spec.inputs]))
    if set(cells) != set(grid_keys):
        return None
    return {o.name: [cells[k].get(o.name, "none") for k in grid_keys] for o in spec.outputs}


def _plain(v: Any) -> Any:
    if isinstance(v, float) and v.is_integer() and abs(v) < 1e15:
        return int(v)
    if isinstance(v, (list, tuple)):
        return [_plain(x) for x in v]
    return v


def fis_to_yaml(spec: FisSpec, comment: str | None = None) -> str:
    """A spec YAML (``fis:`` section) for a FisSpec: terms in the short ``{name, <shape>: [...]}`` form, rules as
    a grid when they are one, else as text rules. Reads back to a FIS that evaluates identically."""
    import yaml

    class _Flow(list):
        pass

    class _Dumper(yaml.SafeDumper):
        pass

    _Dumper.add_representer(_Flow, lambda d, v: d.represent_sequence("tag:yaml.org,2002:seq", v, flow_style=True))

    def term(t):
        out: dict[str, Any] = {"name": t.name, t.type: _Flow(_plain(t.params))}
        if t.formula is not None:
            out["formula"] = t.formula
        if t.label is not None:
            out["label"] = t.label
        return out

    def var(v):
        out: dict[str, Any] = {"name": v.name}
        if v.label is not None:
            out["label"] = v.label
        out.update({"range": _Flow(_plain(list(v.range))), "terms": [term(t) for t in v.terms]})
        if v.default is not None:
            out["default"] = _plain(v.default)
        for k in ("defuzzification", "aggregation", "resolution"):  # an output's own setting (hybrid, fuzzylite files)
            if getattr(v, k, None) is not None:
                out[k] = getattr(v, k)
        return out

    data = spec.model_dump(by_alias=True, exclude_none=True)
    fis: dict[str, Any] = {"name": data["name"]}
    if spec.label is not None:
        fis["label"] = spec.label
    fis |= {k: data[k] for k in ("type", "and", "or", "implication", "aggregation", "defuzzification",
                                 "resolution", "exact_centroid", "clip_inputs")}
    if spec.group_terms:
        fis["group_terms"] = True
    fis["inputs"] = [var(v) for v in spec.inputs]
    fis["outputs"] = [var(v) for v in spec.outputs]
    grid = data["rules"]["grid"] if isinstance(data["rules"], dict) else _grid_of(spec)
    if grid is not None:
        fis["rules"] = {"grid": {k: _Flow(v) for k, v in grid.items()} if isinstance(grid, dict) else _Flow(grid)}
    else:
        text_rules = []
        for r in spec.rules:  # type: ignore[union-attr]
            ante = f" {r.connective} ".join(f"{k} is {v}" for k, v in r.if_.items() if v.strip().lower() != "any") \
                or f"{spec.inputs[0].name} is any"  # no clause: the rule always fires
            cons = ", ".join(f"{k} is {v}" for k, v in r.then.items())
            text_rules.append(f"if {ante} then {cons}" + (f" with {r.weight!r}" if r.weight != 1.0 else ""))
        fis["rules"] = text_rules
    text = yaml.dump({"fis": fis}, Dumper=_Dumper, sort_keys=False, width=120, allow_unicode=True)
    return (f"# {comment}\n" if comment else "") + text


__all__ = ["NAME", "SUFFIXES", "IMPORTABLE", "DESCRIPTION", "to_string", "from_string", "fis_to_yaml"]
