"""Experiment specs: a YAML file naming a case study (``case:``), its FIS, genome, GA and plant sections.

``load_experiment(path, overrides)`` reads the YAML, applies ``--set PATH=VALUE`` overrides to the raw data
(so validation errors still name the field), and hands the data to the case module, which validates its own
sections and builds a ``Problem`` for the GA. Case modules are registered in ``CASES``.
"""

from __future__ import annotations

import hashlib
import importlib
import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from gfstool.errors import SpecError
from gfstool.spec.base import validate
from gfstool.spec.fis import FisSpec
from gfstool.spec.wording import did_you_mean
from gfstool.spec.overrides import apply_overrides, parse_override  # noqa: F401 - re-exported
from gfstool.spec.yamlload import LineMap, load_yaml

#: case name -> module providing ``load_case(experiment) -> Case`` and ``CaseSpec`` (pydantic model)
CASES: dict[str, str] = {
    "cart": "gfstool.cases.cart",
    "f4": "gfstool.cases.f4.study",
    "landing": "gfstool.cases.landing",
    "ode": "gfstool.cases.ode",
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
    if exp is not None and "case" not in exp.data:
        raise SpecError(f"{exp.path}:1: a FIS file, not an experiment: simulate and tune need a spec with case: "
                        f"({', '.join(CASES)}) and its plant; for the FIS itself use gfstool eval, show, explain "
                        f"or check {exp.path}")
    if name not in CASES:
        where = exp.lines.where(("case",)) if exp is not None else "<spec>"
        raise SpecError(f"{where}: case: unknown case {name!r}{did_you_mean(name, CASES)}; known: {', '.join(CASES)}")
    # no ImportError guard: a case module imports only core dependencies, so a failed import is a bug to see;
    # an optional package (dask, rotorpy) is checked where it is used, naming the extra to install
    return importlib.import_module(CASES[name])


def load_experiment(path: str, overrides: list[str] | None = None) -> Experiment:
    data, lines = load_yaml(path)
    if not isinstance(data, dict):
        raise SpecError(f"{path}:1: a spec file is a YAML mapping (case:, fis:, ga:, ...)")
    overrides = list(overrides or [])
    if overrides:
        data = apply_overrides(data, overrides, lines)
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
        mod = importlib.import_module(CASES[name])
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
