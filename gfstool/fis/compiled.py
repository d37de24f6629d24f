"""Compile a FisSpec into frozen numpy arrays (the machine-facing form; see docs/internals.md)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, NamedTuple

import numpy as np

from gfstool.fis import hedges as HG
from gfstool.fis import registry as REG
from gfstool.fis.membership import CODES, LINEAR, TRAP, TRI
import gfstool.spec.fis as SF  # a module reference: gfstool.spec.fis imports the registry from this package

if TYPE_CHECKING:  # pragma: no cover
    from gfstool.spec.fis import FisSpec

# operator codes (gfstool.fis.registry / norms): t-norms for AND and implication, s-norms for OR,
# aggregation codes (0 max, 1 sum, 2 probor, then the other s-norms), defuzzifiers
AND_MIN, AND_PROD = 0, 1
OR_MAX, OR_PROBOR = 0, 1
IMP_MIN, IMP_PROD = 0, 1
AGG_MAX, AGG_SUM, AGG_PROBOR = 0, 1, 2
CENTROID, BISECTOR, MOM, SOM, LOM, WTAVER, WTSUM = range(7)
KIND_MAMDANI, KIND_SUGENO, KIND_TSUKAMOTO = 0, 1, 2
# the exact centroid scales activations all below TINY_ACTIVATION by ACTIVATION_SCALE (a power of two: no bit of
# the centroid changes, but its areas stay out of the subnormal numbers, where a product keeps few bits)
TINY_ACTIVATION, ACTIVATION_SCALE = 2.0 ** -900, 2.0 ** 900
_KIND = {"mamdani": KIND_MAMDANI, "sugeno": KIND_SUGENO, "tsukamoto": KIND_TSUKAMOTO}
_AND = REG.TNORM_CODE
_OR = REG.SNORM_CODE
_IMP = REG.TNORM_CODE
_AGG = REG.AGG_CODE
_DEF = REG.DEFUZZ_CODE


class FisParams(NamedTuple):
    """What varies between individuals of one FIS structure (leading axis P).

    in_params (P, Mi, 4), out_params (P, Mo, K), cons (P, R, n_out) int (-1 = no consequent).
    """

    in_params: np.ndarray
    out_params: np.ndarray
    cons: np.ndarray

    @property
    def size(self) -> int:
        return self.in_params.shape[0]


def _frozen(a: np.ndarray) -> np.ndarray:
    a = np.ascontiguousarray(a)
    a.setflags(write=False)
    return a


@dataclass(frozen=True, eq=False)
class CompiledFis:
    """Arrays of one FIS structure. Field meanings are in docs/internals.md."""

    spec: FisSpec = field(repr=False)
    n_in: int
    n_out: int
    is_sugeno: bool
    in_range: np.ndarray
    out_range: np.ndarray
    default: np.ndarray
    in_type: np.ndarray
    in_var: np.ndarray
    in_start: np.ndarray
    out_type: np.ndarray
    out_var: np.ndarray
    out_start: np.ndarray
    ante: np.ndarray
    neg: np.ndarray
    conn: np.ndarray
    weight: np.ndarray
    cons: np.ndarray
    and_op: int
    or_op: int
    imp_op: int
    agg_op: int
    defuzz_op: int
    resolution: int
    exact_centroid: bool
    clip_inputs: bool
    in_params: np.ndarray
    out_params: np.ndarray
    out_kind: np.ndarray = field(default=None)  # (n_out,) KIND_*: each output's engine
    out_defuzz: np.ndarray = field(default=None)  # (n_out,) each output's defuzzifier code
    out_agg: np.ndarray = field(default=None)  # (n_out,) each output's aggregation code
    group_terms: bool = False
    ante_out: np.ndarray = field(default=None)  # (R, n_out) term of an output read by the rule, -1: none
    neg_out: np.ndarray = field(default=None)  # (R, n_out) that clause negated
    rule_level: np.ndarray = field(default=None)  # (R,) evaluation level (0: inputs only; see rule_levels)
    hedge: np.ndarray = field(default=None)  # (R, n_in, H) hedge codes of each clause, innermost first (fis.hedges)
    hedge_out: np.ndarray = field(default=None)  # (R, n_out, H) the same for clauses on outputs (chained)
    cons_hedge: np.ndarray = field(default=None)  # (R, n_out, Hc) hedges on each conclusion's strength
    out_res: np.ndarray = field(default=None)  # (n_out,) each output's grid size (VariableSpec.resolution)
    out_order: tuple = ()  # output indices in evaluation order (formulas that read outputs after those)
    in_funcs: tuple = ()  # ((input MF index, Expr), ...): function terms of the inputs (names: inputs, x)
    out_funcs: tuple = ()  # ((output MF index, Expr), ...): function consequents (names: inputs)

    @property
    def n_levels(self) -> int:
        """1 + the highest rule level: > 1 when rules read outputs (chained outputs)."""
        return int(self.rule_level.max()) + 1 if self.rule_level.size else 1

    @property
    def max_resolution(self) -> int:
        """The largest output grid (``resolution`` unless an output sets its own)."""
        return max([self.resolution] + [int(r) for r in self.out_res])

    @property
    def hedged(self) -> bool:
        """Some clause or conclusion carries a hedge other than a lone ``not`` (which ``neg`` holds)."""
        return any(a is not None and a.shape[-1] > 0 for a in (self.hedge, self.hedge_out, self.cons_hedge))

    @property
    def uniform(self) -> bool:
        """Every output has the FIS's own engine, defuzzifier and aggregation (no per-output settings)."""
        kind = KIND_SUGENO if self.is_sugeno else KIND_MAMDANI
        return (bool(np.all(self.out_kind == kind)) and bool(np.all(self.out_defuzz == self.defuzz_op))
                and bool(np.all(self.out_agg == self.agg_op)) and not self.group_terms)

    @property
    def n_rules(self) -> int:
        return int(self.ante.shape[0])

    @property
    def n_in_mfs(self) -> int:
        return int(self.in_type.shape[0])

    @property
    def n_out_mfs(self) -> int:
        return int(self.out_type.shape[0])

    @property
    def out_sizes(self) -> np.ndarray:
        """Number of terms per output (n_out,)."""
        return np.diff(self.out_start)

    @property
    def exact_ok(self) -> bool:
        """Whether the exact piecewise-linear centroid applies (tri/trap outputs, max aggregation,
        min/prod implication)."""
        return (not self.is_sugeno and self.defuzz_op == CENTROID and self.agg_op == AGG_MAX
                and self.imp_op in (IMP_MIN, IMP_PROD) and self.uniform
                and bool(np.all((self.out_type == TRI) | (self.out_type == TRAP))))

    def beyond_classic(self) -> str | None:
        """What this FIS uses beyond the classic engine the code exporters mirror (the five tri, trap, gauss,
        gbell, sigmoid MFs and Sugeno consequents, min/prod, max/probor, max/sum/probor aggregation, one
        engine for every output, no chained outputs), or None."""
        codes = set(np.unique(np.concatenate([self.in_type, self.out_type])).tolist())
        extra = sorted(REG.BY_CODE[k].name for k in codes if k > 6)
        if extra:
            return f"membership functions {', '.join(extra)}"
        if self.and_op > AND_PROD or self.imp_op > IMP_PROD:
            return f"t-norm {self.spec.and_ if self.and_op > AND_PROD else self.spec.implication}"
        if self.or_op > OR_PROBOR:
            return f"s-norm {self.spec.or_}"
        if self.agg_op > AGG_PROBOR:
            return f"aggregation {self.spec.aggregation}"
        if self.in_funcs or self.out_funcs:
            return "function terms"
        if not self.uniform:
            return "per-output engines (tsukamoto / hybrid / per-output settings / grouped terms)"
        if self.n_levels > 1:
            return "chained outputs"
        if self.hedged:
            return "hedges"
        if np.any(self.out_res != self.resolution):
            return "per-output resolutions"
        return None

    def params(self, size: int = 1) -> FisParams:
        """The spec's own parameters broadcast to ``size`` individuals (writable copies)."""
        return FisParams(
            np.repeat(self.in_params[None], size, axis=0),
            np.repeat(self.out_params[None], size, axis=0),
            np.repeat(self.cons[None], size, axis=0),
        )


def _var_arrays(variables, width: int, linear_width: int):
    types, var, params, start = [], [], [], [0]
    for i, v in enumerate(variables):
        for t in v.terms:
            types.append(CODES[t.type])
            var.append(i)
            row = np.zeros(width)
            if t.type == "linear":  # a1 .. an in the first columns, c in the last (with the constants' c)
                row[: linear_width - 1] = t.params[:-1]
                row[width - 1] = t.params[-1]
            elif t.type == "constant":
                row[width - 1] = t.params[0]  # c sits where a linear term's constant sits
            elif t.type == "discrete":
                row[:] = np.nan  # the point count is where the nan padding starts
                row[: len(t.params)] = t.params
            else:
                row[: len(t.params)] = t.params
            params.append(row)
        start.append(len(types))
    return (np.array(types, dtype=np.int64), np.array(var, dtype=np.int64),
            np.array(params, dtype=float).reshape(len(types), width), np.array(start, dtype=np.int64))


def _formulas(variables, names: list[str]) -> tuple:
    """((global MF index, compiled Expr), ...) of the function terms of ``variables``."""
    from gfstool.expr import compile_expr

    out, m = [], 0
    for v in variables:
        for t in v.terms:
            if t.type in REG.FORMULA_SHAPES:
                out.append((m, compile_expr(t.formula, names)))
            m += 1
    return tuple(out)


def compile_fis(spec: FisSpec) -> CompiledFis:
    """Compile a validated FisSpec. Grid rules become one rule per grid cell (in grid order)."""
    n_in, n_out = len(spec.inputs), len(spec.outputs)
    kinds = [spec.output_kind(o) for o in spec.outputs]
    sugeno = all(k == "sugeno" for k in kinds)
    # parameter slots: 4 (every fixed-size MF fits), n_in + 1 for Sugeno outputs, more for a long discrete
    in_width = max([4] + [len(t.params) for v in spec.inputs for t in v.terms])
    out_width = max(([n_in + 1] if "sugeno" in kinds else []) + ([4] if set(kinds) - {"sugeno"} else [])
                    + [len(t.params) for v in spec.outputs for t in v.terms if t.type not in ("linear", "constant")])
    in_type, in_var, in_params, in_start = _var_arrays(spec.inputs, in_width, 0)
    out_type, out_var, out_params, out_start = _var_arrays(spec.outputs, out_width, n_in + 1)

    if isinstance(spec.rules, SF.RuleGrid):
        grid = spec.rules.grid if isinstance(spec.rules.grid, dict) else {spec.outputs[0].name: spec.rules.grid}
        sizes = [len(v.terms) for v in spec.inputs]
        n_rules = math.prod(sizes)
        ante = np.array(np.unravel_index(np.arange(n_rules), sizes)).T.astype(np.int64).reshape(n_rules, n_in)
        neg = np.zeros((n_rules, n_in), dtype=bool)
        conn = np.zeros(n_rules, dtype=np.int64)
        weight = np.ones(n_rules)
        cons = np.full((n_rules, n_out), -1, dtype=np.int64)
        ante_out = np.full((n_rules, n_out), -1, dtype=np.int64)
        neg_out = np.zeros((n_rules, n_out), dtype=bool)
        chains: dict = {}
        for o, var in enumerate(spec.outputs):
            cons[:, o] = [-1 if (isinstance(c, str) and c.lower() == "none") or c == -1 else SF.term_index(var, c)
                          for c in grid[var.name]]
    else:
        rules = spec.rules
        n_rules = len(rules)
        ante = np.full((n_rules, n_in), -1, dtype=np.int64)
        neg = np.zeros((n_rules, n_in), dtype=bool)
        conn = np.zeros(n_rules, dtype=np.int64)
        weight = np.ones(n_rules)
        cons = np.full((n_rules, n_out), -1, dtype=np.int64)
        in_pos = {v.name: i for i, v in enumerate(spec.inputs)}
        out_pos = {v.name: i for i, v in enumerate(spec.outputs)}
        ante_out = np.full((n_rules, n_out), -1, dtype=np.int64)
        neg_out = np.zeros((n_rules, n_out), dtype=bool)
        chains = {}  # (array name, r, column) -> hedge codes, innermost first
        for r, rule in enumerate(rules):
            for var, term in rule.if_.items():
                if term.strip().lower() == "any":
                    continue
                hedges, t = SF.clause(term)
                negated = hedges == ("not",)  # a lone not stays in neg / neg_out (the unhedged kernels)
                outer = var in out_pos
                v = spec.outputs[out_pos[var]] if outer else spec.inputs[in_pos[var]]
                k = 0 if t is None else SF.term_index(v, t)  # 'not any': a constant on the first term
                if hedges and not negated:
                    chains[("hedge_out" if outer else "hedge", r, out_pos[var] if outer else in_pos[var])] = \
                        HG.chain_codes(hedges)
                if outer:  # a chained output
                    ante_out[r, out_pos[var]] = k
                    neg_out[r, out_pos[var]] = negated
                    continue
                neg[r, in_pos[var]] = negated
                ante[r, in_pos[var]] = k
            for var, term in rule.then.items():
                hedges, t = SF.clause(term)
                cons[r, out_pos[var]] = SF.term_index(spec.outputs[out_pos[var]], t)
                if hedges:
                    chains[("cons_hedge", r, out_pos[var])] = HG.chain_codes(hedges)
            conn[r] = 1 if rule.connective == "or" else 0
            weight[r] = rule.weight

    hedge_arrays = {}
    for name, cols in (("hedge", n_in), ("hedge_out", n_out), ("cons_hedge", n_out)):
        h = max([len(v) for (a, _, _), v in chains.items() if a == name], default=0)
        arr = np.zeros((n_rules, cols, h), dtype=np.int64)
        for (a, r, j), v in chains.items():
            if a == name:
                arr[r, j, :len(v)] = v
        hedge_arrays[name] = _frozen(arr)

    return CompiledFis(
        spec=spec,
        n_in=n_in,
        n_out=n_out,
        is_sugeno=sugeno,
        in_range=_frozen(np.array([v.range for v in spec.inputs], dtype=float)),
        out_range=_frozen(np.array([v.range for v in spec.outputs], dtype=float)),
        default=_frozen(np.array([v.default_value for v in spec.outputs], dtype=float)),
        in_type=_frozen(in_type), in_var=_frozen(in_var), in_start=_frozen(in_start),
        out_type=_frozen(out_type), out_var=_frozen(out_var), out_start=_frozen(out_start),
        ante=_frozen(ante), neg=_frozen(neg), conn=_frozen(conn), weight=_frozen(weight), cons=_frozen(cons),
        and_op=_AND[spec.and_], or_op=_OR[spec.or_], imp_op=_IMP[spec.implication],
        agg_op=_AGG[spec.aggregation], defuzz_op=_DEF[spec.defuzzification],
        resolution=spec.resolution, exact_centroid=spec.exact_centroid, clip_inputs=spec.clip_inputs,
        in_params=_frozen(in_params), out_params=_frozen(out_params),
        out_kind=_frozen(np.array([_KIND[k] for k in kinds], dtype=np.int64)),
        out_defuzz=_frozen(np.array([_DEF[spec.output_defuzz(o)] for o in spec.outputs], dtype=np.int64)),
        out_agg=_frozen(np.array([_AGG[spec.output_aggregation(o)] for o in spec.outputs], dtype=np.int64)),
        group_terms=bool(spec.group_terms),
        ante_out=_frozen(ante_out), neg_out=_frozen(neg_out), **hedge_arrays,
        out_res=_frozen(np.array([spec.output_resolution(o) for o in spec.outputs], dtype=np.int64)),
        in_funcs=_formulas(spec.inputs, [v.name for v in spec.inputs] + ["x"]),
        out_funcs=_formulas(spec.outputs, [v.name for v in spec.inputs] + [v.name for v in spec.outputs]),
        out_order=tuple(SF.output_order(spec)),
        rule_level=_frozen(np.array(SF.rule_levels(spec), dtype=np.int64).reshape(n_rules)),
    )


__all__ = ["CompiledFis", "FisParams", "compile_fis", "LINEAR"]
