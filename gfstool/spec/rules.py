"""The ``rules:`` section of a FIS spec: explicit rules (``RuleSpec``, read from a string or a mapping), the
thesis's full rule grid (``RuleGrid``) and ``RulesSpec``, the union of the two. Their checks against the FIS's
variables are ``gfstool.spec.fis_checks``'s."""

from __future__ import annotations

import re
from typing import Annotated, Any, Literal, Union

from pydantic import Discriminator, Field, Tag, field_validator, model_validator

from gfstool.spec.base import StrictModel, field_error

_RULE_RE = re.compile(r"^\s*if\s+(?P<ante>.+?)\s+then\s+(?P<cons>.+?)(?:\s+with\s+(?P<w>\S+))?\s*$", re.I)
_CLAUSE_RE = re.compile(r"^\s*(?P<var>\w+)\s+is\s+(?P<val>\w+(?:\s+\w+)*)\s*$", re.I)


class RuleSpec(StrictModel):
    """An explicit rule. Antecedent values are a term name with optional hedges before it (``Good``, ``not
    Good``, ``not very Good``; gfstool.fis.hedges), or ``any`` (input unused); a consequent is a term with
    optional hedges (``very Low``: the hedge applies to the rule's strength for that output, as fuzzylite)."""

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
                raise ValueError(f"cannot read clause {part.strip()!r}: expected '<var> is [hedges] <term>'")
            if c.group("var") in ante:
                raise ValueError(f"input {c.group('var')!r} appears twice in {data!r}")
            ante[c.group("var")] = " ".join(c.group("val").split())
        cons: dict[str, str] = {}
        for part in re.split(r"\s*,\s*|\s+and\s+", m.group("cons"), flags=re.I):
            c = _CLAUSE_RE.match(part)
            if not c:
                raise ValueError(f"cannot read consequent {part.strip()!r}: expected '<var> is [hedges] <term>'")
            if c.group("var") in cons:
                raise ValueError(f"output {c.group('var')!r} appears twice in {data!r}")
            cons[c.group("var")] = " ".join(c.group("val").split())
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
