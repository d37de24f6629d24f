"""Checks of a FIS spec across its sections, and the lookups they are built on: the rules against the
variables (``check_rules``), the order in which outputs whose formulas read other outputs are computed
(``output_order``), the level of each rule in fuzzylite's chained outputs (``rule_levels``), a clause value's
hedges and term (``clause``), a term by name or index (``term_index``). ``gfstool.spec.fis.FisSpec`` runs them
when it validates; errors are ``field_error``s at the offending field."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

from gfstool.spec.base import field_error
from gfstool.spec.rules import RuleGrid
from gfstool.spec.wording import did_you_mean

if TYPE_CHECKING:
    from gfstool.spec.fis import FisSpec, VariableSpec


def check_rules(spec: "FisSpec") -> None:
    """The rules against the variables: a grid's outputs and cell counts, an explicit rule's variables, terms
    and hedges; a cycle of chained outputs is refused (``rule_levels``)."""
    inputs = {v.name: v for v in spec.inputs}
    outputs = {v.name: v for v in spec.outputs}
    if isinstance(spec.rules, RuleGrid):
        grid = spec.rules.grid
        if isinstance(grid, list):
            if len(spec.outputs) != 1:
                raise field_error(("rules", "grid"), "with several outputs, grid maps each output name to its cells")
            grid = {spec.outputs[0].name: grid}
        n_cells = math.prod(len(v.terms) for v in spec.inputs)
        for out_name, cells in grid.items():
            path = ("rules", "grid") if isinstance(spec.rules.grid, list) else ("rules", "grid", out_name)
            if out_name not in outputs:
                raise field_error(path, f"unknown output {out_name!r}{did_you_mean(out_name, outputs)}; "
                                         f"outputs are {list(outputs)}")
            if len(cells) != n_cells:
                raise field_error(path, f"grid needs {n_cells} cells (the product of the inputs' term counts), got {len(cells)}")
            for k, c in enumerate(cells):
                _term_index(outputs[out_name], c, path + (k,), allow_none=True)
        missing = [o for o in outputs if o not in grid]
        if missing:
            raise field_error(("rules", "grid"), f"no grid for output(s) {missing}")
        return
    if not spec.rules:
        raise field_error(("rules",), "at least one rule is needed")
    for r, rule in enumerate(spec.rules):
        used = 0
        for var, term in rule.if_.items():
            if var not in inputs and var not in outputs:
                raise field_error(("rules", r, "if", var), f"unknown input {var!r}{did_you_mean(var, [*inputs, *outputs])}; "
                                                          f"inputs are {list(inputs)}")
            if term.strip().lower() == "any":
                continue
            v = inputs[var] if var in inputs else outputs[var]
            hedges, t = _split(term, ("rules", r, "if", var))
            if t is None:  # a chain ending in 'any' ('not any'): a constant degree, on the variable's first term
                if not v.terms:
                    raise field_error(("rules", r, "if", var), f"{var} has no terms for {term.strip()!r}")
                used += 1
                continue
            # an output in an antecedent (fuzzylite's chained outputs): that output term's activation
            _term_index(v, t, ("rules", r, "if", var))
            used += 1
        if used == 0 and rule.connective == "or":
            raise field_error(("rules", r, "if"), "an 'or' rule needs at least one input clause")
        # no clause ('if x is any then ...'): the rule always fires (fuzzylite's degree 1 of 'any')
        if not rule.then:
            raise field_error(("rules", r, "then"), "a rule needs at least one consequent")
        for var, term in rule.then.items():
            if var not in outputs:
                raise field_error(("rules", r, "then", var), f"unknown output {var!r}{did_you_mean(var, outputs)}; "
                                                            f"outputs are {list(outputs)}")
            hedges, t = _split(term, ("rules", r, "then", var))
            if t is None:
                raise field_error(("rules", r, "then", var), f"a consequent names a term, got {term.strip()!r}")
            _term_index(outputs[var], t, ("rules", r, "then", var))
    rule_levels(spec)  # refuses a cycle of outputs


def formula_reads(spec: "FisSpec") -> list[set[str]]:
    """Per output, the other outputs its function consequents' formulas read."""
    from gfstool.expr import compile_expr

    outs = [o.name for o in spec.outputs]
    names = [v.name for v in spec.inputs] + outs
    return [{n for t in o.terms if t.formula is not None for n in compile_expr(t.formula, names).names_used
             if n in outs and n != o.name} for o in spec.outputs]


def output_order(spec: "FisSpec") -> list[int]:
    """Output indices in evaluation order: an output whose formulas read other outputs after them (fuzzylite
    defuzzifies in declaration order, which its example files respect); a cycle is refused, naming it."""
    reads = formula_reads(spec)
    pos = {o.name: k for k, o in enumerate(spec.outputs)}
    order: list[int] = []
    state: dict[int, int] = {}

    def visit(k: int, path: list[int]) -> None:
        if state.get(k) == 1:
            cycle = [spec.outputs[j].name for j in path[path.index(k):]] + [spec.outputs[k].name]
            raise field_error(("outputs", path[-1], "terms"), f"formulas read each other in a cycle: {' -> '.join(cycle)}")
        if state.get(k) == 2:
            return
        state[k] = 1
        for name in sorted(reads[k], key=pos.get):
            visit(pos[name], path + [k])
        state[k] = 2
        order.append(k)

    for k in range(len(spec.outputs)):
        visit(k, [])
    return order


def rule_levels(spec: "FisSpec") -> list[int]:
    """Evaluation level of each explicit rule: 0 when its antecedent reads inputs only, else 1 + the highest
    level of the rules concluding an output it reads (fuzzylite's chained outputs, evaluated in dependency
    order). A cycle of outputs is refused, naming it."""
    outputs = [o.name for o in spec.outputs]
    if isinstance(spec.rules, RuleGrid):
        return [0] * math.prod(len(v.terms) for v in spec.inputs)
    reads = [{v for v, t in rule.if_.items() if v in outputs and t.strip().lower() != "any"} for rule in spec.rules]
    writes = [set(rule.then) for rule in spec.rules]
    deps = {o: set().union(*([reads[r] for r in range(len(reads)) if o in writes[r]] or [set()])) for o in outputs}
    state: dict[str, int] = {}
    level: dict[str, int] = {}

    def visit(o: str, path: list[str]) -> int:
        if state.get(o) == 1:
            cycle = path[path.index(o):] + [o]
            # the rule closing the cycle: it concludes the last output on the path and reads o
            r = next(r for r in range(len(reads)) if cycle[-2] in writes[r] and o in reads[r])
            raise field_error(("rules", r), f"outputs form a cycle: {' -> '.join(reversed(cycle))}")
        if o not in level:
            state[o] = 1
            level[o] = 1 + max([visit(d, path + [o]) for d in deps[o]], default=-1)
            state[o] = 2
        return level[o]

    for o in outputs:
        visit(o, [])
    return [1 + max((level[o] for o in reads[r]), default=-1) for r in range(len(reads))]


def _split(value: str, path: tuple[Any, ...]) -> tuple[tuple[str, ...], str | None]:
    """(hedges, term) of a clause value (gfstool.fis.hedges.split_value), errors at ``path``."""
    from gfstool.fis.hedges import split_value

    try:
        return split_value(value)
    except ValueError as exc:
        raise field_error(path, str(exc)) from None


def clause(value: str) -> tuple[tuple[str, ...], str | None]:
    """Public form of the clause split (spec already validated): ``'not very Good'`` -> (('not', 'very'), 'Good')."""
    return _split(value, ())


def _term_index(var: VariableSpec, cell: int | str, path: tuple[Any, ...], allow_none: bool = False) -> int:
    """Index of a term given by name or 0-based index; -1 / 'none' for an empty grid cell."""
    if isinstance(cell, str):
        if allow_none and cell.lower() == "none":
            return -1
        if cell in var.labels:
            return var.labels.index(cell)
        raise field_error(path, f"{var.name} has no term {cell!r}{did_you_mean(cell, var.labels)}; "
                               f"its terms are {var.labels}")
    if allow_none and cell == -1:
        return -1
    if not 0 <= cell < len(var.terms):
        raise field_error(path, f"rule index {cell} out of range for {var.name} (0..{len(var.terms) - 1})")
    return cell


def term_index(var: VariableSpec, cell: int | str) -> int:
    """Public form of the term lookup (spec already validated)."""
    return _term_index(var, cell, ())
