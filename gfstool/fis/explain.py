"""Why a FIS produced its value: per rule, the firing strength, the antecedent that set it, the implied set
and the rule's share of the defuzzified value; per output, the aggregated set.

Built on the engine's own functions (``evaluate.firing``, ``membership.membership_mixed``, ``mf_centre``,
``evaluate.exact_centroid``); the value it reports is recomputed from the attributed sets and equals
``evaluate`` (tests check 1e-12).

Shares (``value_share``, output units, they sum to the value):

- weighted average (Mamdani ``wtaver``, Sugeno ``wtaver``): ``w_r c_r / sum w``; with max aggregation a term's
  activation is its strongest rule's, so a weaker rule with the same consequent gets 0 (ties split equally);
- centroid: the rule's part of the aggregated set's moment over its area, ``int_{A_r} y g dy / int g dy``,
  where the aggregated set g is split between rules pointwise: with max aggregation each point goes to the
  rule whose implied set is the maximum there (ties split), with sum aggregation each rule keeps its own
  implied set (exact), with probor in proportion to the implied sets. Where implied sets overlap under max
  or probor, this split is a convention, i.e. an approximation of "how much the rule contributed". The shares
  are computed on the FIS's output grid; with ``exact_centroid`` they sum to the grid centroid, which differs
  from the exact value by the grid's discretisation (``share_gap``).

``weight_share`` is the rule's fraction of the aggregated area (centroid) or of the total weight (averages),
in [0, 1], summing to 1 over the rules of an output that fired.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from gfstool.fis import compiled as C
from gfstool.fis.compiled import CompiledFis, compile_fis
from gfstool.fis import hedges as HG
from gfstool.fis.evaluate import conclusion_strengths, evaluate_with_info, exact_centroid, firing
from gfstool.fis.membership import CONSTANT, membership_mixed, mf_centre
from gfstool.spec.fis import FisSpec

CHUNK_BYTES = 32 * 2**20
SHARE_POINTS = 4001  # grid of the centroid shares when the value itself is the exact centroid


def rule_text(c: CompiledFis, r: int) -> str:
    """Rule ``r`` (0-based, compiled order) in words: ``if x2 is Far and v2 is Zero then F is Positive``."""
    spec = c.spec
    clauses = []
    for j, v in enumerate(spec.inputs):
        k = int(c.ante[r, j])
        if k >= 0:
            clauses.append(HG.clause_text(v.name, c.hedge[r, j], bool(c.neg[r, j]), v.terms[k].name))
    cons = [HG.clause_text(o.name, c.cons_hedge[r, q], False, o.terms[int(c.cons[r, q])].name)
            for q, o in enumerate(spec.outputs) if c.cons[r, q] >= 0]
    text = f"if {(' and ' if c.conn[r] == 0 else ' or ').join(clauses) or 'always'} then {', '.join(cons) or 'nothing'}"
    if c.weight[r] != 1:
        text += f" with {c.weight[r]:g}"
    return text


def memberships(c: CompiledFis, x: np.ndarray) -> np.ndarray:
    """Input memberships of every input MF. ``x (B, n_in)`` -> ``(B, Mi)`` (after the FIS's input clipping)."""
    if c.clip_inputs:
        x = np.clip(x, c.in_range[:, 0], c.in_range[:, 1])
    return membership_mixed(c.in_type, c.in_params[None], x[..., c.in_var])


def strengths(c: CompiledFis, x: np.ndarray) -> np.ndarray:
    """Firing strengths (weight included) of the spec's own parameters. ``x (B, n_in)`` -> ``(B, R)``."""
    return firing(c, c.in_params[None], np.asarray(x, dtype=float)[None])[0]


@dataclass
class Attribution:
    """Per output o, for B points: value (B,), no_fire (B,) bool, weight_share and value_share (B, R)
    (NaN value_share where a defuzzifier has no additive split), grid sums, and for a single point the
    sets: grid y (N,), implied (B, R, N), aggregated (B, N) (None for averages)."""

    value: np.ndarray
    no_fire: np.ndarray
    weight_share: np.ndarray
    value_share: np.ndarray
    share_sum: np.ndarray
    exact_shares: bool
    grid: np.ndarray | None = None
    implied: np.ndarray | None = None
    aggregated: np.ndarray | None = None
    centres: np.ndarray | None = None  # (B, R) the value each rule points to (term centre or Sugeno z)


def _split_ties(w: np.ndarray, cons: np.ndarray, K: int) -> tuple[np.ndarray, np.ndarray]:
    """Max aggregation of rule strengths per term. w (B, R), cons (R,) -> act (B, K), rule's part (B, R)."""
    B, R = w.shape
    act = np.zeros((B, K))
    part = np.zeros((B, R))
    for k in range(K):
        sel = cons == k
        if not sel.any():
            continue
        wk = w[:, sel]
        act[:, k] = wk.max(axis=1)
        top = (wk == act[:, k:k + 1]) & (wk > 0)
        part[:, sel] = np.where(top, act[:, k:k + 1] / np.maximum(top.sum(axis=1, keepdims=True), 1), 0.0)
    return act, part


def _average(c: CompiledFis, o: int, w: np.ndarray, x: np.ndarray) -> Attribution:
    """Weighted averages: Mamdani wtaver (term centres) and Sugeno (rule outputs z_r)."""
    s0, s1 = int(c.out_start[o]), int(c.out_start[o + 1])
    cons = c.cons[:, o]
    has = cons >= 0
    p = c.out_params[s0:s1]
    B, R = w.shape
    if c.is_sugeno:
        if c.clip_inputs:
            x = np.clip(x, c.in_range[:, 0], c.in_range[:, 1])
        const = c.out_type[s0:s1] == CONSTANT
        z = np.where(const, p[:, -1], x @ p[:, :-1].T + p[:, -1])  # (B, K)
        zr = np.where(has, z[:, np.maximum(cons, 0)], 0.0)
        part = np.where(has, w, 0.0)
    else:
        centres = np.array([float(mf_centre(int(t), p[j])) for j, t in enumerate(c.out_type[s0:s1])])
        zr = np.broadcast_to(np.where(has, centres[np.maximum(cons, 0)], 0.0), (B, R))
        if c.agg_op == C.AGG_MAX:
            _, part = _split_ties(w, np.where(has, cons, -1), s1 - s0)
        else:
            part = np.where(has, w, 0.0)
    tot = part.sum(axis=1)
    empty = ~(tot > 0)
    safe = np.where(empty, 1.0, tot)[:, None]
    wsh = part / safe
    num = (part * zr).sum(axis=1)
    if c.is_sugeno and c.defuzz_op == C.WTSUM:
        vsh = part * zr
        val = num
    else:
        vsh = wsh * zr
        val = num / safe[:, 0]
    val = np.where(empty, c.default[o], val)
    return Attribution(val, empty, wsh, np.where(empty[:, None], 0.0, vsh), vsh.sum(axis=1), True,
                       centres=np.array(zr))


def _centroid_like(c: CompiledFis, o: int, w: np.ndarray, keep_sets: bool) -> Attribution:
    """Grid defuzzifiers: implied sets per rule on the output grid, split of the aggregated set."""
    s0, s1 = int(c.out_start[o]), int(c.out_start[o + 1])
    K = s1 - s0
    types = c.out_type[s0:s1]
    p = c.out_params[s0:s1]
    lo, hi = c.out_range[o]
    exact_value = c.defuzz_op == C.CENTROID and c.exact_centroid and c.exact_ok
    # the engine's grid where it defuzzifies on one; a finer one where only the shares are taken from it
    y = np.linspace(lo, hi, max(c.resolution, SHARE_POINTS) if exact_value else int(c.out_res[o]))
    mu = membership_mixed(types, p[None, :, :], y[:, None]).T  # (K, N)
    cons = c.cons[:, o]
    has = cons >= 0
    mu_r = np.where(has[:, None], mu[np.maximum(cons, 0)], 0.0)  # (R, N)
    wr = np.where(has, w, 0.0)[..., None]  # (B, R, 1)
    imp = np.minimum(wr, mu_r) if c.imp_op == C.IMP_MIN else wr * mu_r  # (B, R, N)
    if c.agg_op == C.AGG_MAX:
        g = imp.max(axis=1)
        top = (imp == g[:, None]) & (g[:, None] > 0)
        piece = np.where(top, g[:, None] / np.maximum(top.sum(axis=1, keepdims=True), 1), 0.0)
    elif c.agg_op == C.AGG_SUM:
        g = imp.sum(axis=1)
        piece = imp
    else:
        with np.errstate(divide="ignore"):
            g = -np.expm1(np.log1p(-np.minimum(imp, 1.0)).sum(axis=1))
        tot = imp.sum(axis=1, keepdims=True)
        piece = np.where(tot > 0, imp / np.where(tot > 0, tot, 1.0), 0.0) * g[:, None]
    area = g.sum(axis=-1)
    empty = ~(area > 0)
    safe = np.where(empty, 1.0, area)
    wsh = piece.sum(axis=-1) / safe[:, None]
    vsh = (piece * y).sum(axis=-1) / safe[:, None]
    grid_val = (g * y).sum(axis=-1) / safe
    exact = c.agg_op == C.AGG_SUM
    if exact_value:
        wk = np.where(has, w, 0.0)[..., None] * (cons[:, None] == np.arange(K))  # (B, R, K)
        val, _ = exact_centroid(types, p[None], wk.max(axis=1)[None], lo, hi, c.imp_op)
        val = val[0]
    elif c.defuzz_op == C.CENTROID:
        val = grid_val
    else:  # bisector / mom / som / lom: no additive split of the value
        val = evaluate_with_info_sets(c, o, g, y)
        vsh = np.full_like(vsh, np.nan)
    val = np.where(empty, c.default[o], val)
    vsh = np.where(empty[:, None], 0.0, vsh)
    centres = np.where(piece.sum(axis=-1) > 0, (piece * y).sum(axis=-1) / np.maximum(piece.sum(axis=-1), 1e-300),
                       np.nan)
    out = Attribution(val, empty, wsh, vsh, vsh.sum(axis=1), exact, centres=centres)
    if keep_sets:
        out.grid, out.implied, out.aggregated = y, imp, g
    return out


def evaluate_with_info_sets(c: CompiledFis, o: int, g: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Grid defuzzifiers other than the centroid, applied to aggregated sets g (B, N): the engine's own."""
    from gfstool.fis.evaluate import _defuzz_grid

    return _defuzz_grid(c.defuzz_op, y, g)[0]


def attribute(c: CompiledFis, x: np.ndarray, keep_sets: bool = False) -> tuple[np.ndarray, list[Attribution]]:
    """Strengths ``(B, R)`` and one Attribution per output for inputs ``x (B, n_in)`` (chunked along B)."""
    x = np.atleast_2d(np.asarray(x, dtype=float))
    B = x.shape[0]
    per = 8 * max(c.n_rules, 1) * (max(c.resolution, SHARE_POINTS) if not c.is_sugeno else 1) * 4
    step = B if keep_sets else max(1, min(B, CHUNK_BYTES // per))
    ws, outs = [], []
    for s in range(0, B, step):
        xs = x[s:s + step]
        w = strengths(c, xs)
        ws.append(w)
        row = []
        for o in range(c.n_out):
            wo = conclusion_strengths(c, w, o)  # hedged conclusions ('then u is very Low'): very(w) for u
            if c.is_sugeno or c.defuzz_op == C.WTAVER:
                row.append(_average(c, o, wo, xs))
            else:
                row.append(_centroid_like(c, o, wo, keep_sets))
        outs.append(row)
    w = np.concatenate(ws)
    if len(outs) == 1:
        return w, outs[0]
    merged = []
    for o in range(c.n_out):
        parts = [row[o] for row in outs]
        merged.append(Attribution(*(np.concatenate([getattr(a, f) for a in parts])
                                    for f in ("value", "no_fire", "weight_share", "value_share", "share_sum")),
                                  parts[0].exact_shares,
                                  centres=np.concatenate([a.centres for a in parts])))
    return w, merged


# ------------------------------------------------------------------------------------------- one point


@dataclass
class RuleFiring:
    """One rule at one point. ``index`` is 1-based (compiled order, grid cells row by row)."""

    index: int
    text: str
    strength: float
    antecedents: list[dict[str, Any]]
    decided_by: str | None
    consequents: dict[str, str]
    value_share: dict[str, float | None]
    weight_share: dict[str, float]

    @property
    def fired(self) -> bool:
        return self.strength > 0


@dataclass
class OutputExplanation:
    name: str
    value: float
    defuzzification: str
    no_rule_fired: bool
    share_sum: float
    shares_exact: bool
    note: str
    grid: np.ndarray | None = field(default=None, repr=False)
    implied: np.ndarray | None = field(default=None, repr=False)  # (R, N)
    aggregated: np.ndarray | None = field(default=None, repr=False)  # (N,)


@dataclass
class Explanation:
    spec: FisSpec
    x: np.ndarray
    x_used: np.ndarray
    rules: list[RuleFiring]
    outputs: list[OutputExplanation]

    @property
    def fired(self) -> list[RuleFiring]:
        return [r for r in self.rules if r.fired]

    @property
    def not_fired(self) -> list[RuleFiring]:
        return [r for r in self.rules if not r.fired]

    def to_dict(self) -> dict[str, Any]:
        def num(v):
            return None if v is None or not np.isfinite(v) else float(v)

        def rule(r: RuleFiring):
            return {"index": r.index, "rule": r.text, "strength": float(r.strength), "decided_by": r.decided_by,
                    "antecedents": r.antecedents, "consequents": r.consequents,
                    "value_share": {k: num(v) for k, v in r.value_share.items()},
                    "weight_share": {k: num(v) for k, v in r.weight_share.items()}}

        return {
            "fis": self.spec.name,
            "inputs": {v.name: float(xi) for v, xi in zip(self.spec.inputs, self.x)},
            "inputs_used": {v.name: float(xi) for v, xi in zip(self.spec.inputs, self.x_used)},
            "outputs": [{"name": o.name, "value": float(o.value), "defuzzification": o.defuzzification,
                         "no_rule_fired": o.no_rule_fired, "share_sum": num(o.share_sum),
                         "shares_exact": o.shares_exact, "note": o.note,
                         "aggregated": None if o.aggregated is None else
                         {"y": [float(v) for v in o.grid], "mu": [float(v) for v in o.aggregated]}}
                        for o in self.outputs],
            "fired": [rule(r) for r in self.fired],
            "not_fired": [rule(r) for r in self.not_fired],
        }


def _share_note(c: CompiledFis, a: Attribution, value: float) -> str:
    if c.is_sugeno or c.defuzz_op == C.WTAVER:
        return "shares w_r c_r / sum w (exact)" if not (c.is_sugeno and c.defuzz_op == C.WTSUM) \
            else "shares w_r z_r (exact)"
    if c.defuzz_op != C.CENTROID:
        return f"{c.spec.defuzzification}: no additive split of the value; weight shares are area fractions"
    how = {C.AGG_MAX: "each point of the aggregated set to the rule whose implied set is the maximum there",
           C.AGG_SUM: "each rule's own implied set (exact for sum aggregation)",
           C.AGG_PROBOR: "the aggregated set in proportion to the implied sets"}[c.agg_op]
    exact_value = c.exact_centroid and c.exact_ok
    n = max(c.resolution, SHARE_POINTS) if exact_value else c.resolution
    note = f"centroid shares: moment of {how}, over the total area, on {n} grid points"
    if not a.exact_shares:
        note += "; an approximation where implied sets overlap"
    if exact_value:
        note += f"; they sum to the grid centroid {float(a.share_sum[0]):.9g}, the exact centroid is {value:.9g}"
    return note


def explain(spec: FisSpec, x) -> Explanation:
    """Explain one input vector ``x (n_in,)`` of a FIS with its own parameters."""
    c = compile_fis(spec)
    x = np.asarray(x, dtype=float).reshape(-1)
    x_used = np.clip(x, c.in_range[:, 0], c.in_range[:, 1]) if c.clip_inputs else x.copy()
    w, atts = attribute(c, x[None], keep_sets=True)
    mu = memberships(c, x[None])[0]
    rules = []
    for r in range(c.n_rules):
        ante = []
        for j, v in enumerate(spec.inputs):
            k = int(c.ante[r, j])
            if k < 0:
                continue
            m = float(mu[int(c.in_start[j]) + k])
            neg = bool(c.neg[r, j])
            m = 1.0 - m if neg else m
            if c.hedge.shape[-1]:  # the hedged degree (the term's membership is the chain's innermost input)
                m = float(HG.np_chain(c.hedge[r, j][None], np.array([m]))[0])
            ante.append({"input": v.name, "term": HG.clause_text(v.name, c.hedge[r, j], neg, v.terms[k].name)[len(v.name) + 4:],
                         "x": float(x_used[j]), "mu": m})
        decided = None
        if len(ante) > 1 and ((c.conn[r] == 0 and c.and_op == C.AND_MIN) or (c.conn[r] == 1 and c.or_op == C.OR_MAX)):
            vals = [a["mu"] for a in ante]
            pick = int(np.argmin(vals) if c.conn[r] == 0 else np.argmax(vals))
            decided = f"{ante[pick]['input']} is {ante[pick]['term']}"
        elif len(ante) == 1:
            decided = f"{ante[0]['input']} is {ante[0]['term']}"
        cons = {o.name: o.terms[int(c.cons[r, q])].name for q, o in enumerate(spec.outputs) if c.cons[r, q] >= 0}
        rules.append(RuleFiring(
            r + 1, rule_text(c, r), float(w[0, r]), ante, decided, cons,
            {o.name: float(atts[q].value_share[0, r]) for q, o in enumerate(spec.outputs) if c.cons[r, q] >= 0},
            {o.name: float(atts[q].weight_share[0, r]) for q, o in enumerate(spec.outputs) if c.cons[r, q] >= 0}))
    outs = []
    for q, (o, a) in enumerate(zip(spec.outputs, atts)):
        value = float(a.value[0])
        method = spec.defuzzification + (" (exact)" if c.defuzz_op == C.CENTROID and c.exact_centroid
                                              and c.exact_ok else "")
        outs.append(OutputExplanation(
            o.name, value, method, bool(a.no_fire[0]), float(a.share_sum[0]), a.exact_shares,
            "no rule fired: the output default was used" if a.no_fire[0] else _share_note(c, a, value),
            a.grid, None if a.implied is None else a.implied[0], None if a.aggregated is None else a.aggregated[0]))
    return Explanation(spec, x, x_used, rules, outs)


def check_against_engine(spec: FisSpec, x: np.ndarray) -> float:
    """Largest |explained value - evaluate| over points ``x (B, n_in)`` (the engine's own evaluation)."""
    c = compile_fis(spec)
    _, atts = attribute(c, x)
    y, _ = evaluate_with_info(c, None, np.atleast_2d(x))
    return float(max(np.abs(a.value - y[:, o]).max() for o, a in enumerate(atts)))


__all__ = ["Attribution", "Explanation", "OutputExplanation", "RuleFiring", "attribute", "check_against_engine",
           "explain", "memberships", "rule_text", "strengths"]


# --------------------------------------------------------------------------------- closed-loop traces


@dataclass
class RuleTrace:
    """Rule activity along a closed-loop trajectory of T control steps.

    t (T,) s; inputs (T, n_in) the FIS inputs; strengths (T, R); weight_share / value_share (T, R, n_out);
    control (T, n_out) the FIS outputs recomputed here; simulated (T, n_out) the loop's own (after saturation,
    NaN where unknown); control_error the largest |saturated recomputed - simulated|; columns: states etc.
    """

    spec: FisSpec
    scenario: str
    t: np.ndarray
    inputs: np.ndarray
    strengths: np.ndarray
    weight_share: np.ndarray
    value_share: np.ndarray
    control: np.ndarray
    simulated: np.ndarray
    control_error: float
    columns: dict[str, np.ndarray] = field(default_factory=dict)
    notes: list[str] = field(default_factory=list)

    @property
    def rule_texts(self) -> list[str]:
        c = compile_fis(self.spec)
        return [rule_text(c, r) for r in range(c.n_rules)]


def trace(spec: FisSpec, t: np.ndarray, x_in: np.ndarray, simulated: np.ndarray | None = None,
          u_lo: np.ndarray | None = None, u_hi: np.ndarray | None = None, scenario: str = "",
          columns: dict[str, np.ndarray] | None = None) -> RuleTrace:
    """Strengths and shares at every step of a trajectory. ``x_in (T, n_in)`` are the FIS inputs the loop
    fed the controller; ``simulated (T, n_out)`` the controls it applied, checked against the FIS outputs
    recomputed here and saturated to [u_lo, u_hi]."""
    c = compile_fis(spec)
    x_in = np.asarray(x_in, dtype=float)
    w, atts = attribute(c, x_in)
    y = np.stack([a.value for a in atts], axis=-1)
    sim = np.full_like(y, np.nan) if simulated is None else np.asarray(simulated, dtype=float).reshape(y.shape)
    lo = -np.inf if u_lo is None else np.asarray(u_lo, dtype=float)
    hi = np.inf if u_hi is None else np.asarray(u_hi, dtype=float)
    err = np.abs(np.clip(y, lo, hi) - sim)
    return RuleTrace(spec, scenario, np.asarray(t, dtype=float), x_in, w,
                     np.stack([a.weight_share for a in atts], axis=-1),
                     np.stack([a.value_share for a in atts], axis=-1), y, sim,
                     float(np.nanmax(err)) if np.isfinite(err).any() else float("nan"), dict(columns or {}))


def _dt_weights(t: np.ndarray) -> np.ndarray:
    """Time each sample stands for (trapezoid rule: half the interval on either side), s."""
    if t.size < 2:
        return np.ones_like(t)
    d = np.diff(t)
    w = np.zeros_like(t)
    w[:-1] += 0.5 * d
    w[1:] += 0.5 * d
    return w


def coverage(tr: RuleTrace, threshold: float = 0.05) -> list[dict[str, Any]]:
    """Per rule: the share of the traced time it fires above ``threshold``, its mean weight share (fraction
    of the aggregated area / total weight, time-weighted) per output, its peak strength."""
    wt = _dt_weights(tr.t)
    total = wt.sum() if wt.sum() > 0 else 1.0
    texts = tr.rule_texts
    out = []
    for r, text in enumerate(texts):
        s = tr.strengths[:, r]
        out.append({
            "index": r + 1, "rule": text,
            "time_fired": float((wt * (s > threshold)).sum() / total),
            "mean_weight_share": {o.name: float((wt * np.nan_to_num(tr.weight_share[:, r, q])).sum() / total)
                                  for q, o in enumerate(tr.spec.outputs)},
            "max_strength": float(s.max()) if s.size else 0.0,
        })
    return out


def never_fired(traces: list[RuleTrace]) -> list[dict[str, Any]]:
    """Rules that fire at no step of any trace (candidates to prune)."""
    if not traces:
        return []
    top = np.max([tr.strengths.max(axis=0) for tr in traces], axis=0)
    texts = traces[0].rule_texts
    return [{"index": r + 1, "rule": texts[r]} for r in range(len(texts)) if not top[r] > 0]


__all__ += ["RuleTrace", "coverage", "never_fired", "trace"]
