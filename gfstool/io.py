"""Loading a FIS from any file the CLI accepts: a spec YAML (with a ``fis:`` section or a bare FIS), a thesis
``.fis`` file (with or without header), or an interchange format detected by content or suffix."""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from gfstool.errors import SpecError
from gfstool.files import read_text
from gfstool import notation as thesis
from gfstool.spec.base import validate
from gfstool.spec.fis import FisSpec
from gfstool.spec.yamlload import loads_yaml


@dataclass
class LoadedFis:
    spec: FisSpec
    path: str
    fmt: str
    header: dict[str, Any] = field(default_factory=dict)

    @property
    def source_spec(self) -> str | None:
        """The experiment spec this FIS came from (``.fis`` header ``spec:``), resolved against the file."""
        s = self.header.get("spec")
        if not s:
            return None
        p = Path(s)
        if not p.is_absolute() and not p.exists():
            cand = Path(self.path).parent / p
            if cand.exists():
                return str(cand)
        return str(p)


def detect_format(text: str, suffix: str) -> str:
    stripped = text.lstrip()
    if stripped.startswith("[System]") or stripped.startswith("%"):
        return "matlab"
    if stripped.startswith("(") or stripped.startswith("#"):
        first = next((ln for ln in stripped.splitlines() if not ln.lstrip().startswith("#") and ln.strip()), "")
        if first.lstrip().startswith("("):
            return "thesis"
    try:
        from gfstool import formats

        detected = formats.detect(text, suffix)  # type: ignore[attr-defined]
        if detected:
            return detected
    except (ImportError, AttributeError):
        pass
    if suffix in (".yaml", ".yml"):
        return "yaml"
    if stripped.startswith("{"):
        return "json"
    return "yaml"


def fis_from_yaml(text: str, source: str) -> FisSpec:
    data, lines = loads_yaml(text, source)
    if isinstance(data, dict) and "fis" in data:
        return validate(FisSpec, data["fis"], lines, ("fis",))
    if isinstance(data, dict) and "inputs" in data:
        return validate(FisSpec, data, lines)
    raise SpecError(f"{source}: no FIS here: expected a 'fis:' section or a FIS with 'inputs:'")


def load_fis(path: str | os.PathLike[str]) -> LoadedFis:
    """Load a FIS from a file of any supported kind."""
    p = Path(path)
    text = read_text(p)
    if not text.strip():
        raise SpecError(f"{p}: file is empty")
    fmt = detect_format(text, p.suffix.lower())
    if fmt == "thesis":
        return LoadedFis(thesis.from_string(text, str(p)), str(p), fmt, thesis.read_header(text))
    if fmt == "yaml":
        return LoadedFis(fis_from_yaml(text, str(p)), str(p), fmt)
    try:
        from gfstool import formats
    except ImportError:
        raise SpecError(f"{p}: looks like {fmt} format, which this build cannot read") from None
    import_text = getattr(formats, "import_text", None)
    if import_text is None:
        raise SpecError(f"{p}: looks like {fmt} format, which this build cannot read yet")
    return LoadedFis(import_text(text, fmt, str(p)), str(p), fmt)


def _grid_of(spec: FisSpec) -> dict[str, list[str]] | None:
    """The rule grid an explicit rule list amounts to (every cell exactly once, all inputs, AND, weight 1, no
    NOT), as term names per output; None when the rules are not such a grid."""
    import itertools

    if not isinstance(spec.rules, list):
        return None
    names = [v.name for v in spec.inputs]
    cells: dict[tuple[str, ...], dict[str, str]] = {}
    for r in spec.rules:
        if r.connective != "and" or r.weight != 1.0 or set(r.if_) != set(names):
            return None
        key = tuple(r.if_[n].strip() for n in names)
        if key in cells or any(k.lower().startswith("not ") or k.lower() == "any" for k in key):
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

    def var(v):
        out: dict[str, Any] = {"name": v.name, "range": _Flow(_plain(list(v.range))),
                               "terms": [{"name": t.name, t.type: _Flow(_plain(t.params))} for t in v.terms]}
        if v.default is not None:
            out["default"] = _plain(v.default)
        return out

    data = spec.model_dump(by_alias=True, exclude_none=True)
    fis: dict[str, Any] = {k: data[k] for k in ("name", "type", "and", "or", "implication", "aggregation",
                                                 "defuzzification", "resolution", "exact_centroid", "clip_inputs")}
    fis["inputs"] = [var(v) for v in spec.inputs]
    fis["outputs"] = [var(v) for v in spec.outputs]
    grid = data["rules"]["grid"] if isinstance(data["rules"], dict) else _grid_of(spec)
    if grid is not None:
        fis["rules"] = {"grid": {k: _Flow(v) for k, v in grid.items()} if isinstance(grid, dict) else _Flow(grid)}
    else:
        text_rules = []
        for r in spec.rules:  # type: ignore[union-attr]
            ante = f" {r.connective} ".join(f"{k} is {v}" for k, v in r.if_.items() if v.strip().lower() != "any")
            cons = ", ".join(f"{k} is {v}" for k, v in r.then.items())
            text_rules.append(f"if {ante} then {cons}" + (f" with {r.weight!r}" if r.weight != 1.0 else ""))
        fis["rules"] = text_rules
    text = yaml.dump({"fis": fis}, Dumper=_Dumper, sort_keys=False, width=120, allow_unicode=True)
    return (f"# {comment}\n" if comment else "") + text
