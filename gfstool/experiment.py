"""Experiment specs: a YAML file naming a case study (``case:``), its FIS, genome, GA and plant sections.

``load_experiment(path, overrides)`` reads the YAML, applies ``--set PATH=VALUE`` overrides to the raw data
(so validation errors still name the field), and hands the data to the case module, which validates its own
sections and builds a ``Problem`` for the GA. Case modules are registered in ``CASES``.
"""

from __future__ import annotations

import copy
import hashlib
import importlib
import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from gfstool.errors import SpecError
from gfstool.spec.base import validate
from gfstool.spec.fis import FisSpec
from gfstool.spec.yamlload import LineMap, load_yaml, loads_yaml

#: case name -> module providing ``load_case(experiment) -> Case`` and ``CaseSpec`` (pydantic model)
CASES: dict[str, str] = {
    "cart": "gfstool.cases.cart_case",
    "f4": "gfstool.cases.f4_case",
    "landing": "gfstool.cases.landing_case",
    "ode": "gfstool.cases.ode_case",
}


@dataclass
class Experiment:
    """A loaded experiment spec: raw data after overrides, line map, and where it came from."""

    path: str
    data: dict[str, Any]
    lines: LineMap
    overrides: list[str] = field(default_factory=list)

    @property
    def case(self) -> str:
        return str(self.data.get("case", "fis"))

    @property
    def name(self) -> str:
        return str(self.data.get("name", Path(self.path).stem))

    def fis(self) -> FisSpec | None:
        if "fis" not in self.data:
            return None
        return validate(FisSpec, self.data["fis"], self.lines, ("fis",))

    def resolved_text(self) -> str:
        """The spec after overrides, as canonical JSON (what run.json records and hashes)."""
        return json.dumps(self.data, sort_keys=True, separators=(",", ":"), default=str)

    @property
    def spec_hash(self) -> str:
        return hashlib.sha256(self.resolved_text().encode()).hexdigest()

    def load_case(self):
        """Validate the case sections and return the case object (see ``gfstool.cases.base.Case``)."""
        mod = case_module(self.case, self)
        return mod.load_case(self)


def case_module(name: str, exp: Experiment | None = None):
    if name not in CASES:
        where = exp.lines.where(("case",)) if exp is not None else "<spec>"
        raise SpecError(f"{where}: case: unknown case {name!r}; known: {', '.join(CASES)}")
    try:
        return importlib.import_module(CASES[name])
    except ImportError as exc:
        raise SpecError(f"case {name!r} is not available in this build ({exc})") from None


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


def apply_overrides(data: dict[str, Any], overrides: list[str]) -> dict[str, Any]:
    """A deep copy of ``data`` with each ``PATH=VALUE`` set; intermediate mappings are created."""
    data = copy.deepcopy(data)
    for item in overrides:
        path, value = parse_override(item)
        node: Any = data
        for i, key in enumerate(path[:-1]):
            if isinstance(node, list):
                if not isinstance(key, int) or not -len(node) <= key < len(node):
                    raise SpecError(f"--set {item}: {'.'.join(map(str, path[:i + 1]))}: no such list index")
                node = node[key]
            elif isinstance(node, dict):
                if key not in node:
                    node[key] = {}
                node = node[key]
            else:
                raise SpecError(f"--set {item}: {'.'.join(map(str, path[:i]))} is a value, not a section")
        last = path[-1]
        if isinstance(node, list):
            if not isinstance(last, int) or not -len(node) <= last < len(node):
                raise SpecError(f"--set {item}: no such list index {last}")
            node[last] = value
        elif isinstance(node, dict):
            node[last] = value
        else:
            raise SpecError(f"--set {item}: {'.'.join(map(str, path[:-1]))} is a value, not a section")
    return data


def load_experiment(path: str, overrides: list[str] | None = None) -> Experiment:
    data, lines = load_yaml(path)
    if not isinstance(data, dict):
        raise SpecError(f"{path}:1: a spec file is a YAML mapping (case:, fis:, ga:, ...)")
    overrides = list(overrides or [])
    if overrides:
        data = apply_overrides(data, overrides)
    return Experiment(str(path), data, lines, overrides)


def load_any(path: str):
    """An Experiment for spec YAML files with ``case:``, else a LoadedFis (FIS file or FIS-only spec).

    Everything is validated, so that ``gfstool validate`` reports every section's errors.
    """
    from gfstool.io import load_fis

    if Path(path).suffix.lower() in (".yaml", ".yml"):
        exp = load_experiment(path)
        if "case" in exp.data:
            exp.load_case()
            return exp
        if "ga" in exp.data:
            from gfstool.spec.ga import GaSpec

            validate(GaSpec, exp.data["ga"], exp.lines, ("ga",))
    return load_fis(path)


def describe(obj) -> str:
    from gfstool.io import LoadedFis

    if isinstance(obj, LoadedFis):
        s = obj.spec
        from gfstool.fis.compiled import compile_fis

        c = compile_fis(s)
        return (f"{s.type} FIS {s.name!r}: {c.n_in} input(s) ({', '.join(v.name for v in s.inputs)}), "
                f"{c.n_out} output(s) ({', '.join(v.name for v in s.outputs)}), {c.n_rules} rule(s)")
    return f"{obj.case} experiment {obj.name!r}"


def json_schema(which: str = "experiment") -> dict[str, Any]:
    """JSON Schema of the spec files (``fis`` for a FIS alone)."""
    if which == "fis":
        return FisSpec.model_json_schema(by_alias=True)
    if which != "experiment":
        raise SpecError(f"--model {which!r}: expected experiment or fis")
    schemas: list[dict[str, Any]] = []
    for name in CASES:
        try:
            mod = importlib.import_module(CASES[name])
        except ImportError:
            continue
        model = getattr(mod, "CaseSpec", None)
        if model is not None:
            schemas.append(model.model_json_schema(by_alias=True))
    schema: dict[str, Any] = {
        "$schema": "https://json-schema.org/draft/2020-12/schema",
        "title": "gfstool spec",
        "description": "A gfstool spec: a case study (case: cart|f4|landing|ode) or a FIS alone (fis:).",
        "anyOf": schemas + [{"type": "object", "properties": {"fis": FisSpec.model_json_schema(by_alias=True)},
                             "required": ["fis"]}],
    }
    return schema
