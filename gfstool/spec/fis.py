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
"""

from __future__ import annotations

import math
import re
from typing import Annotated, Any, Literal, Union

from pydantic import Discriminator, Field, Tag, field_validator, model_validator

from gfstool.spec.base import StrictModel, field_error

SHAPES = ("tri", "trap", "gauss", "gbell", "sigmoid", "constant", "linear")
#: number of parameters per shape; ``linear`` has n_inputs + 1 and is checked against the FIS
N_PARAMS = {"tri": 3, "trap": 4, "gauss": 2, "gbell": 3, "sigmoid": 2, "constant": 1}
SUGENO_SHAPES = ("constant", "linear")
#: words with a meaning in rules and grids, so not usable as term names (compared case-insensitively)
RESERVED_TERMS = ("any", "none", "not")
_IDENT = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$")


def _check_identifier(value: str, what: str) -> str:
    if not _IDENT.match(value):
        raise ValueError(f"{what} {value!r} must be an identifier (letters, digits, _; not starting with a digit)")
    return value


class TermSpec(StrictModel):
    """One linguistic term: a membership function (or a Sugeno consequent) with its parameters.

    Parameter order follows MATLAB: tri ``a b c``, trap ``a b c d``, gauss ``sigma c``, gbell ``a b c``,
    sigmoid ``a c`` (slope, centre), constant ``c``, linear ``a1 .. an c``.
    """

    name: str
    type: Literal["tri", "trap", "gauss", "gbell", "sigmoid", "constant", "linear"]
    params: list[float]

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
        n = N_PARAMS.get(self.type)
        if n is not None and len(p) != n:
            raise field_error(("params",), f"{self.type} takes {n} parameters, got {len(p)}")
        if self.type in ("tri", "trap") and any(a > b for a, b in zip(p, p[1:])):
            raise field_error(("params",), f"{self.type} points must be sorted, got {p}")
        if self.type == "tri" and p[0] == p[2]:
            raise field_error(("params",), f"tri has zero width: {p}")
        if self.type == "trap" and p[0] == p[3]:
            raise field_error(("params",), f"trap has zero width: {p}")
        if self.type == "gauss" and p[0] <= 0:
            raise field_error(("params",), f"gauss sigma must be > 0, got {p[0]}")
        if self.type == "gbell" and p[0] <= 0:
            raise field_error(("params",), f"gbell width a must be > 0, got {p[0]}")
        return self


class VariableSpec(StrictModel):
    """An input or output variable: name, universe ``range = [lo, hi]``, terms, and (outputs) a default.

    ``default`` is the output used when no rule fires (the range midpoint when unset).
    """

    name: str
    range: tuple[float, float]
    terms: list[TermSpec] = Field(min_length=1)
    default: float | None = None

    @field_validator("name")
    @classmethod
    def _name(cls, v: str) -> str:
        return _check_identifier(v, "variable name")

    @model_validator(mode="after")
    def _check(self) -> "VariableSpec":
        lo, hi = self.range
        if not (math.isfinite(lo) and math.isfinite(hi) and lo < hi):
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


_RULE_RE = re.compile(r"^\s*if\s+(?P<ante>.+?)\s+then\s+(?P<cons>.+?)(?:\s+with\s+(?P<w>\S+))?\s*$", re.I)
_CLAUSE_RE = re.compile(r"^\s*(?P<var>\w+)\s+is\s+(?P<not>not\s+)?(?P<term>\w+)\s*$", re.I)


class RuleSpec(StrictModel):
    """An explicit rule. Antecedent values are a term name, ``not <term>``, or ``any`` (input unused)."""

    if_: dict[str, str] = Field(alias="if")
    then: dict[str, str]
    connective: Literal["and", "or"] = "and"
    weight: float = Field(default=1.0, ge=0.0, le=1.0)

    @model_validator(mode="before")
    @classmethod
    def _from_string(cls, data: Any) -> Any:
        if not isinstance(data, str):
            return data
        # whitespace runs as single spaces: the same rule, and _RULE_RE's three adjacent \s+/.+? stay linear
        # (on "if" + 4000 spaces + "x" the raw match took 325 s)
        m = _RULE_RE.match(" ".join(data.split()))
        if not m:
            raise ValueError(f"expected 'if <var> is <term> [and|or ...] then <var> is <term> [with w]', got {data!r}")
        ante_text = m.group("ante")
        conns = {c.lower() for c in re.findall(r"\s(and|or)\s", ante_text, re.I)}
        if len(conns) > 1:
            raise ValueError(f"a rule uses one connective (and or or), got both in {data!r}")
        parts = re.split(r"\s+(?:and|or)\s+", ante_text, flags=re.I)
        ante: dict[str, str] = {}
        for part in parts:
            c = _CLAUSE_RE.match(part)
            if not c:
                raise ValueError(f"cannot read clause {part.strip()!r}: expected '<var> is [not] <term>'")
            if c.group("var") in ante:
                raise ValueError(f"input {c.group('var')!r} appears twice in {data!r}")
            ante[c.group("var")] = ("not " if c.group("not") else "") + c.group("term")
        cons: dict[str, str] = {}
        for part in re.split(r"\s*,\s*|\s+and\s+", m.group("cons"), flags=re.I):
            c = _CLAUSE_RE.match(part)
            if not c or c.group("not"):
                raise ValueError(f"cannot read consequent {part.strip()!r}: expected '<var> is <term>'")
            if c.group("var") in cons:
                raise ValueError(f"output {c.group('var')!r} appears twice in {data!r}")
            cons[c.group("var")] = c.group("term")
        out: dict[str, Any] = {"if": ante, "then": cons, "connective": conns.pop() if conns else "and"}
        if m.group("w") is not None:
            try:
                out["weight"] = float(m.group("w"))
            except ValueError:
                raise ValueError(f"rule weight {m.group('w')!r} is not a number") from None
        return out


class RuleGrid(StrictModel):
    """The thesis's full rule grid: one consequent per cell of the input grid, per output.

    Cells are ordered row-major over the inputs in declaration order (the first input varies slowest,
    like ``itertools.product``): for inputs with 3 and 3 terms, cell ``3*i + j`` is (term i of input 1,
    term j of input 2). A cell holds an output term name, its 0-based index, or -1 / ``none`` for "no rule".
    With one output ``grid`` may be the list itself.
    """

    grid: dict[str, list[Union[int, str]]] | list[Union[int, str]]

    @field_validator("grid", mode="before")
    @classmethod
    def _no_bool_or_float_cells(cls, v: Any) -> Any:
        # pydantic's lax int would read YAML true/false as 1/0 and 1.0 as 1: a cell is a term name or an index
        groups = v.items() if isinstance(v, dict) else [(None, v)]
        for name, cells in groups:
            if not isinstance(cells, list):
                continue
            for k, c in enumerate(cells):
                if isinstance(c, (bool, float)):
                    path = (k,) if name is None else (name, k)
                    raise field_error(path, f"a grid cell is a term name or an integer index, got {c!r}")
        return v


def _rules_kind(value: Any) -> str:
    return "[grid]" if isinstance(value, (dict, RuleGrid)) else "[list]"


# A rule written as a string is a RuleSpec (its before-validator parses it). A plain ``str`` member here would
# win pydantic's smart union and leave the string unparsed and unchecked. The callable discriminator picks
# the member from the data's shape, so errors name one member only; bracketed tags are dropped from paths.
RulesSpec = Annotated[
    Union[Annotated[RuleGrid, Tag("[grid]")], Annotated[list[RuleSpec], Tag("[list]")]],
    Discriminator(_rules_kind),
]


class FisSpec(StrictModel):
    """A Mamdani or Sugeno FIS. Operators default to Mamdani min-max with centroid defuzzification."""

    name: str = "fis"
    type: Literal["mamdani", "sugeno"] = "mamdani"
    and_: Literal["min", "prod"] = Field(default="min", alias="and")
    or_: Literal["max", "probor"] = Field(default="max", alias="or")
    implication: Literal["min", "prod"] = "min"
    aggregation: Literal["max", "sum", "probor"] = "max"
    defuzzification: Literal["centroid", "bisector", "mom", "som", "lom", "wtaver", "wtsum"] = "centroid"
    resolution: Annotated[int, Field(ge=11, le=100_001)] = 201
    exact_centroid: bool = False
    clip_inputs: bool = True
    inputs: list[VariableSpec] = Field(min_length=1)
    outputs: list[VariableSpec] = Field(min_length=1)
    rules: RulesSpec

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
        for kind, variables in (("inputs", self.inputs), ("outputs", self.outputs)):
            for i, v in enumerate(variables):
                for j, t in enumerate(v.terms):
                    sugeno_term = t.type in SUGENO_SHAPES
                    if kind == "inputs" and sugeno_term:
                        raise field_error((kind, i, "terms", j, "type"), f"{t.type} is a Sugeno consequent, not an input MF")
                    if kind == "outputs" and self.type == "sugeno" and not sugeno_term:
                        raise field_error((kind, i, "terms", j, "type"), f"Sugeno outputs take constant or linear terms, got {t.type}")
                    if kind == "outputs" and self.type == "mamdani" and sugeno_term:
                        raise field_error((kind, i, "terms", j, "type"), f"{t.type} terms need type: sugeno")
                    if t.type == "linear" and len(t.params) != len(self.inputs) + 1:
                        raise field_error((kind, i, "terms", j, "params"),
                                          f"linear takes n_inputs + 1 = {len(self.inputs) + 1} parameters, got {len(t.params)}")
        if self.type == "sugeno" and self.defuzzification not in ("wtaver", "wtsum"):
            raise field_error(("defuzzification",), "Sugeno FIS defuzzify with wtaver or wtsum")
        if self.type == "mamdani" and self.defuzzification == "wtsum":
            raise field_error(("defuzzification",), "wtsum is for Sugeno; Mamdani takes centroid, bisector, mom, som, lom or wtaver")
        self._check_rules()
        return self

    def _check_rules(self) -> None:
        inputs = {v.name: v for v in self.inputs}
        outputs = {v.name: v for v in self.outputs}
        if isinstance(self.rules, RuleGrid):
            grid = self.rules.grid
            if isinstance(grid, list):
                if len(self.outputs) != 1:
                    raise field_error(("rules", "grid"), "with several outputs, grid maps each output name to its cells")
                grid = {self.outputs[0].name: grid}
            n_cells = math.prod(len(v.terms) for v in self.inputs)
            for out_name, cells in grid.items():
                path = ("rules", "grid") if isinstance(self.rules.grid, list) else ("rules", "grid", out_name)
                if out_name not in outputs:
                    raise field_error(path, f"unknown output {out_name!r}; outputs are {list(outputs)}")
                if len(cells) != n_cells:
                    raise field_error(path, f"grid needs {n_cells} cells (the product of the inputs' term counts), got {len(cells)}")
                for k, c in enumerate(cells):
                    _term_index(outputs[out_name], c, path + (k,), allow_none=True)
            missing = [o for o in outputs if o not in grid]
            if missing:
                raise field_error(("rules", "grid"), f"no grid for output(s) {missing}")
            return
        if not self.rules:
            raise field_error(("rules",), "at least one rule is needed")
        for r, rule in enumerate(self.rules):
            used = 0
            for var, term in rule.if_.items():
                if var not in inputs:
                    raise field_error(("rules", r, "if", var), f"unknown input {var!r}; inputs are {list(inputs)}")
                t = term.strip()
                if t.lower() == "any":
                    continue
                if t.lower().startswith("not "):
                    t = t[4:].strip()
                _term_index(inputs[var], t, ("rules", r, "if", var))
                used += 1
            if used == 0:
                raise field_error(("rules", r, "if"), "a rule needs at least one input clause")
            if not rule.then:
                raise field_error(("rules", r, "then"), "a rule needs at least one consequent")
            for var, term in rule.then.items():
                if var not in outputs:
                    raise field_error(("rules", r, "then", var), f"unknown output {var!r}; outputs are {list(outputs)}")
                _term_index(outputs[var], term, ("rules", r, "then", var))


def _term_index(var: VariableSpec, cell: int | str, path: tuple[Any, ...], allow_none: bool = False) -> int:
    """Index of a term given by name or 0-based index; -1 / 'none' for an empty grid cell."""
    if isinstance(cell, str):
        if allow_none and cell.lower() == "none":
            return -1
        if cell in var.labels:
            return var.labels.index(cell)
        raise field_error(path, f"{var.name} has no term {cell!r}; its terms are {var.labels}")
    if allow_none and cell == -1:
        return -1
    if not 0 <= cell < len(var.terms):
        raise field_error(path, f"rule index {cell} out of range for {var.name} (0..{len(var.terms) - 1})")
    return cell


def term_index(var: VariableSpec, cell: int | str) -> int:
    """Public form of the term lookup (spec already validated)."""
    return _term_index(var, cell, ())
