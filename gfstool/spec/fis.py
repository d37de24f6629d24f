"""Pydantic models of a fuzzy inference system (FIS) as written in YAML.

Example::

    name: fan
    inputs:
      - name: temperature
        range: [0, 100]
        terms:
          - {name: Cool, trap: [0, 0, 55, 65]}
          - {name: Warm, tri: [55, 65, 75]}
          - {name: Hot, trap: [65, 75, 100, 100]}
    outputs:
      - name: speed
        range: [0, 1]
        terms: [{name: Off, tri: [0, 0, 0.25]}, {name: Low, tri: [0, 0.25, 1]}, {name: High, tri: [0.25, 1, 1]}]
    rules:
      grid: [Off, Low, High]          # one consequent per cell of the input grid (see ``RuleGrid``)

A term is ``{name, <shape>: [params]}`` (or ``{name, type, params}``). Rules are either a ``grid`` or a list of
explicit rules, each a string ``"if temperature is not Cool and ... then speed is Low with 0.5"`` or a mapping
``{if: {temperature: Cool}, then: {speed: Low}, connective: and, weight: 1}``.

The rules' models are ``gfstool.spec.rules``'s, the checks across sections (rules against variables,
output order, rule levels) ``gfstool.spec.fis_checks``'s; this module re-exports their names.
"""

from __future__ import annotations

import math
import re
from typing import Annotated, Any, Literal

from pydantic import Field, SerializerFunctionWrapHandler, field_validator, model_serializer, model_validator

from gfstool.fis import registry as REG
from gfstool.spec.base import StrictModel, field_error
from gfstool.spec.fis_checks import (  # noqa: F401 (re-exported)
    _split, _term_index, check_rules, clause, formula_reads, output_order, rule_levels, term_index)
from gfstool.spec.rules import _CLAUSE_RE, _RULE_RE, RuleGrid, RuleSpec, RulesSpec, _rules_kind  # noqa: F401
from gfstool.spec.wording import did_you_mean

#: every MF type (gfstool.fis.registry; docs/fis.md has the definitions)
SHAPES = REG.SHAPES
#: number of parameters per shape; ``linear`` has n_inputs + 1 and is checked against the FIS, ``discrete``
#: takes x/y pairs
N_PARAMS = REG.N_PARAMS
SUGENO_SHAPES = REG.SUGENO_SHAPES
ShapeName = Literal[REG.SHAPES]  # type: ignore[valid-type]
TNormName = Literal[REG.TNORM_NAMES]  # type: ignore[valid-type]
SNormName = Literal[REG.SNORM_NAMES]  # type: ignore[valid-type]
AggName = Literal[REG.AGGREGATIONS]  # type: ignore[valid-type]
DefuzzName = Literal[REG.DEFUZZ_NAMES]  # type: ignore[valid-type]
#: words with a meaning in rules and grids, so not usable as term names (compared case-insensitively)
RESERVED_TERMS = ("any", "none", "not")
_IDENT = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$")


def _check_identifier(value: str, what: str) -> str:
    if not _IDENT.match(value):
        raise ValueError(f"{what} {value!r} must be an identifier (letters, digits, _; not starting with a digit)")
    return value


def _drop_unset(data: dict, keys: tuple[str, ...]) -> dict:
    """Leave out optional keys added after the file formats were fixed when they are unset, so that every
    dump (JSON export, run.json) of a FIS that does not use them is what it always was."""
    for k in keys:
        if data.get(k) is None:
            data.pop(k, None)
    return data


class TermSpec(StrictModel):
    """One linguistic term: a membership function (or a Sugeno consequent) with its parameters.

    Parameter order follows MATLAB: tri ``a b c``, trap ``a b c d``, gauss ``sigma c``, gbell ``a b c``,
    sigmoid ``a c`` (slope, centre), constant ``c``, linear ``a1 .. an c``; fuzzylite's where MATLAB has no
    such MF (the registry's ``params`` names; docs/fis.md).
    """

    name: str
    type: ShapeName
    params: list[float] = Field(default_factory=list)
    #: ``function`` terms: a formula of the input variables (and ``x``, the variable's value, for an input
    #: term) in gfstool.expr's language, e.g. ``"0.5 * (temperature + x) / 100"``
    formula: str | None = None
    #: the name as a file wrote it (spaces, hyphens, unicode, ``none`` ...) when ``name`` had to be derived
    label: str | None = None

    @model_serializer(mode="wrap")
    def _dump(self, handler: SerializerFunctionWrapHandler) -> dict:
        return _drop_unset(handler(self), ("formula",))

    @model_validator(mode="before")
    @classmethod
    def _short_form(cls, data: Any) -> Any:
        if isinstance(data, dict) and "type" not in data:
            shapes = [k for k in data if k in SHAPES]
            if len(shapes) > 1:
                raise ValueError(f"a term has one shape, got {', '.join(shapes)}")
            if shapes:
                data = dict(data)
                data["params"] = data.pop(shapes[0])
                data["type"] = shapes[0]
            elif "params" not in data:
                unknown = [k for k in data if k != "name"]
                if len(unknown) == 1:  # a misspelled shape key: say so instead of 'type' and 'params' missing
                    k = unknown[0]
                    raise field_error((k,), f"unknown key {k!r}{did_you_mean(str(k), SHAPES)}; "
                                            f"a term is {{name, <shape>: [params]}}, shapes: {', '.join(SHAPES)}")
        return data

    @field_validator("name")
    @classmethod
    def _name(cls, v: str) -> str:
        if v.lower() in RESERVED_TERMS:
            raise ValueError(f"term name {v!r} is reserved (rules use any / not, grids use none)")
        return _check_identifier(v, "term name")

    @model_validator(mode="after")
    def _params(self) -> "TermSpec":
        p = self.params
        if not all(math.isfinite(v) for v in p):
            raise field_error(("params",), "parameters must be finite numbers")
        if (self.type in REG.FORMULA_SHAPES) != (self.formula is not None):
            raise field_error(("formula",), f"a {self.type} term takes a formula" if self.formula is None
                              else f"formula is for function terms, not {self.type}")
        why = REG.check_params(self.type, p)
        if why is not None:
            if why.startswith("points must be sorted"):
                why = f"{self.type} {why}"
            raise field_error(("params",), why)
        return self


class VariableSpec(StrictModel):
    """An input or output variable: name, universe ``range = [lo, hi]``, terms, and (outputs) a default.

    ``default`` is the output used when no rule fires (the range midpoint when unset). Outputs may set
    their own ``defuzzification`` and ``aggregation`` (fuzzylite sets them per output; a hybrid FIS mixes
    a centroid output with weighted-average ones); unset, the FIS's apply.
    """

    name: str
    range: tuple[float, float]
    terms: list[TermSpec]  # an input may have none (MATLAB's NumMFs=0: an input no rule uses)
    default: float | None = None
    label: str | None = None  # display name as written in a file (see TermSpec.label)
    defuzzification: DefuzzName | None = None
    aggregation: AggName | None = None
    #: an output's own grid size for its grid defuzzifier (fuzzylite's per-output ``Centroid 500``); unset: the FIS's
    resolution: Annotated[int, Field(ge=11, le=100_001)] | None = None

    @model_serializer(mode="wrap")
    def _dump(self, handler: SerializerFunctionWrapHandler) -> dict:
        return _drop_unset(handler(self), ("defuzzification", "aggregation", "resolution"))

    @field_validator("name")
    @classmethod
    def _name(cls, v: str) -> str:
        return _check_identifier(v, "variable name")

    @model_validator(mode="after")
    def _check(self) -> "VariableSpec":
        lo, hi = self.range
        # a Sugeno output's range is only its default's place: MATLAB writes Range=[0 0] for some
        sugeno = bool(self.terms) and all(t.type in SUGENO_SHAPES for t in self.terms)
        if not (math.isfinite(lo) and math.isfinite(hi) and (lo < hi or (sugeno and lo == hi))):
            raise field_error(("range",), f"range must be [lo, hi] with lo < hi, got [{lo}, {hi}]")
        if self.default is not None and not math.isfinite(self.default):
            raise field_error(("default",), f"default must be a finite number, got {self.default}")
        seen: set[str] = set()
        for i, t in enumerate(self.terms):
            if t.name in seen:
                raise field_error(("terms", i, "name"), f"duplicate term name {t.name!r}")
            seen.add(t.name)
        return self

    @property
    def labels(self) -> list[str]:
        return [t.name for t in self.terms]

    @property
    def default_value(self) -> float:
        return 0.5 * (self.range[0] + self.range[1]) if self.default is None else self.default


class FisSpec(StrictModel):
    """A Mamdani, Sugeno, Tsukamoto or hybrid FIS. Operators default to Mamdani min-max with centroid
    defuzzification; every t-norm, s-norm and defuzzifier of the registry is accepted (docs/fis.md).

    ``tsukamoto``: every output term is monotonic (ramp, sshape, zshape, concave, sigmoid) and the output is
    the weighted average (or sum) of each term's inverse at its activation. ``hybrid``: each output is
    Sugeno (constant/linear terms), Tsukamoto (monotonic terms and a weighted defuzzifier) or Mamdani.
    ``group_terms``: weighted defuzzifiers weigh each output term once, its rules' strengths combined with
    the aggregation (fuzzylite); off, each rule counts (MATLAB's Sugeno). Tsukamoto always groups.
    """

    name: str = "fis"
    type: Literal["mamdani", "sugeno", "tsukamoto", "hybrid"] = "mamdani"
    and_: TNormName = Field(default="min", alias="and")
    or_: SNormName = Field(default="max", alias="or")
    implication: TNormName = "min"
    aggregation: AggName = "max"
    defuzzification: DefuzzName = "centroid"
    group_terms: bool = False

    @model_serializer(mode="wrap")
    def _dump(self, handler: SerializerFunctionWrapHandler) -> dict:
        data = handler(self)
        if data.get("group_terms") is False:
            data.pop("group_terms")
        return data
    resolution: Annotated[int, Field(ge=11, le=100_001)] = 201
    exact_centroid: bool = False
    clip_inputs: bool = True
    inputs: list[VariableSpec] = Field(min_length=1)
    outputs: list[VariableSpec] = Field(min_length=1)
    rules: RulesSpec
    label: str | None = None  # display name as written in a file (see TermSpec.label)

    @field_validator("name")
    @classmethod
    def _name(cls, v: str) -> str:
        return _check_identifier(v, "FIS name")

    @model_validator(mode="after")
    def _check(self) -> "FisSpec":
        names = [v.name for v in self.inputs] + [v.name for v in self.outputs]
        for i, v in enumerate(self.inputs):
            if names.count(v.name) > 1:
                raise field_error(("inputs", i, "name"), f"duplicate variable name {v.name!r}")
        for i, v in enumerate(self.outputs):
            if names.count(v.name) > 1:
                raise field_error(("outputs", i, "name"), f"duplicate variable name {v.name!r}")
        for i, v in enumerate(self.outputs):
            if not v.terms:
                raise field_error(("outputs", i, "terms"), "an output needs at least one term")
        if isinstance(self.rules, RuleGrid) and not all(v.terms for v in self.inputs):
            raise field_error(("rules",), "a rule grid needs terms on every input; use explicit rules")
        for kind, variables in (("inputs", self.inputs), ("outputs", self.outputs)):
            for i, v in enumerate(variables):
                if kind == "inputs" and (v.defuzzification is not None or v.aggregation is not None
                                         or v.resolution is not None):
                    raise field_error((kind, i), "defuzzification, aggregation and resolution belong to outputs")
                for j, t in enumerate(v.terms):
                    if t.type in REG.FORMULA_SHAPES:
                        self._check_formula(kind, i, j, t)
                        continue
                    sugeno_term = t.type in SUGENO_SHAPES
                    if kind == "inputs" and sugeno_term:
                        raise field_error((kind, i, "terms", j, "type"), f"{t.type} is a Sugeno consequent, not an input MF")
                    if kind == "outputs" and self.type == "sugeno" and not sugeno_term:
                        raise field_error((kind, i, "terms", j, "type"), f"Sugeno outputs take constant or linear terms, got {t.type}")
                    if kind == "outputs" and self.type in ("mamdani", "tsukamoto") and sugeno_term:
                        raise field_error((kind, i, "terms", j, "type"), f"{t.type} terms need type: sugeno")
                    if kind == "outputs" and self.type == "tsukamoto" and t.type not in REG.MONOTONIC:
                        raise field_error((kind, i, "terms", j, "type"),
                                          f"Tsukamoto outputs take monotonic terms ({', '.join(REG.MONOTONIC)}), got {t.type}")
                    if t.type == "linear" and len(t.params) != len(self.inputs) + 1:
                        raise field_error((kind, i, "terms", j, "params"),
                                          f"linear takes n_inputs + 1 = {len(self.inputs) + 1} parameters, got {len(t.params)}")
        for i, o in enumerate(self.outputs):
            self._check_output(i, o)
        check_rules(self)
        output_order(self)  # refuses formulas that read each other in a cycle
        return self

    def _check_formula(self, kind: str, i: int, j: int, t: TermSpec) -> None:
        """A function term: an input MF of the inputs and x, or a Sugeno consequent of the inputs."""
        from gfstool.errors import SpecError
        from gfstool.expr import compile_expr

        path = (kind, i, "terms", j, "formula")
        if kind == "outputs" and self.output_kind(self.outputs[i]) != "sugeno":
            raise field_error(path, "function terms are input MFs or Sugeno consequents (type: sugeno or hybrid)")
        # a consequent may read other outputs' values (fuzzylite: diffFx = fabs(outputFx - trueFx)), computed first
        names = [v.name for v in self.inputs] + (["x"] if kind == "inputs" else
                                                 [o.name for k, o in enumerate(self.outputs) if k != i])
        if "x" in [v.name for v in self.inputs] and kind == "inputs":
            raise field_error(path, "x is the term's own variable in a formula: rename the input called x")
        try:
            compile_expr(t.formula or "", names)
        except SpecError as exc:
            raise field_error(path, str(exc).splitlines()[0]) from None

    def output_kind(self, o: "VariableSpec") -> str:
        """'mamdani', 'sugeno' or 'tsukamoto': how output ``o`` is inferred (see the class docstring)."""
        if self.type != "hybrid":
            return self.type
        if all(t.type in SUGENO_SHAPES or t.type in REG.FORMULA_SHAPES for t in o.terms):
            return "sugeno"
        if self.output_defuzz(o) in ("wtaver", "wtsum") and all(t.type in REG.MONOTONIC for t in o.terms):
            return "tsukamoto"
        return "mamdani"

    def output_defuzz(self, o: "VariableSpec") -> str:
        return o.defuzzification or self.defuzzification

    def output_aggregation(self, o: "VariableSpec") -> str:
        return o.aggregation or self.aggregation

    def output_resolution(self, o: "VariableSpec") -> int:
        return o.resolution or self.resolution

    def _check_output(self, i: int, o: "VariableSpec") -> None:
        kind, d = self.output_kind(o), self.output_defuzz(o)
        path = ("outputs", i, "defuzzification") if o.defuzzification else ("defuzzification",)
        if kind == "mamdani" and any(t.type in SUGENO_SHAPES + REG.FORMULA_SHAPES for t in o.terms):
            raise field_error(("outputs", i, "terms"), "an output mixes Sugeno (constant/linear) and fuzzy terms")
        if kind == "sugeno" and d not in ("wtaver", "wtsum"):
            raise field_error(path, "Sugeno FIS defuzzify with wtaver or wtsum")
        if kind == "tsukamoto" and d not in ("wtaver", "wtsum"):
            raise field_error(path, "Tsukamoto outputs defuzzify with wtaver or wtsum")
        if kind == "mamdani" and d == "wtsum":
            raise field_error(path, "wtsum is for Sugeno; Mamdani takes centroid, bisector, mom, som, lom or wtaver")
        if kind == "mamdani" and d == "wtaver":
            for j, t in enumerate(o.terms):
                if REG.BY_NAME[t.type].centre is None:
                    raise field_error(("outputs", i, "terms", j, "type"),
                                      f"{t.type} has no centre for wtaver; use a grid defuzzifier")
