"""A slow, obviously-correct scalar FIS evaluator, straight from the textbook definitions. Tests only.

It reads the FisSpec directly (not the compiled arrays) so that it shares no code with the fast paths.
"""

from __future__ import annotations

import math

from gfstool.fis.norms import ref_snorm, ref_tnorm
from gfstool.fis.registry import BY_NAME
from gfstool.spec.fis import FisSpec, RuleGrid, TermSpec, output_order, rule_levels


def mu(term: TermSpec, x: float) -> float:
    """Membership of ``term`` at x: the registry's ``ref`` function (plain Python, one formula per type)."""
    f = BY_NAME[term.type].ref
    if f is None:
        raise ValueError(term.type)
    return f(list(term.params), x)


def formula_value(text: str, env: dict[str, float]) -> float:
    """A function term's formula at scalar values, through gfstool.expr's scalar-mode Python source (code
    regenerated from the validated tree, never the text itself) run with ``math``: an evaluation path of its
    own, independent of ``Expr.__call__``'s numpy one."""
    import numpy as np

    from gfstool.expr import to_python_source

    src = to_python_source(text, env, mode="scalar")
    return float(eval(src, {"__builtins__": {"min": min, "max": max, "abs": abs, "float": float},  # noqa: S307
                             "math": math, "np": np}, dict(env)))


def _fold(op, name: str, vals, start: float) -> float:
    acc = start
    for v in vals:
        acc = op(name, acc, v)
    return acc


#: fuzzylite's hedges (fuzzylite/src/hedge/*.cpp), written out again here, apart from gfstool.fis.hedges
_HEDGE = {
    "not": lambda m: 1.0 - m,
    "somewhat": math.sqrt,
    "very": lambda m: m * m,
    "extremely": lambda m: 2.0 * m * m if m <= 0.5 else 1.0 - 2.0 * (1.0 - m) * (1.0 - m),
    "seldom": lambda m: math.sqrt(0.5 * m) if m <= 0.5 else 1.0 - math.sqrt(0.5 * (1.0 - m)),
    "any": lambda m: 1.0,
}


def _hedged(words: tuple[str, ...], m: float) -> float:
    """The written hedges (outer first) applied from the term outwards."""
    for h in reversed(words):
        m = _HEDGE[h](m)
    return m


def _value(text: str) -> tuple[tuple[str, ...], str | None]:
    """'not very Good' -> (('not', 'very'), 'Good'); 'not any' -> (('not', 'any'), None)."""
    words = text.split()
    if words[-1].lower() == "any":
        return tuple(w.lower() for w in words), None
    return tuple(w.lower() for w in words[:-1]), words[-1]


def _rules(spec: FisSpec):
    """Yield (antecedent {input: (term, hedges)}, connective, weight, consequents {output: (term index,
    hedges)}); hedges as written, outer first."""
    if isinstance(spec.rules, RuleGrid):
        grid = spec.rules.grid if isinstance(spec.rules.grid, dict) else {spec.outputs[0].name: spec.rules.grid}
        sizes = [len(v.terms) for v in spec.inputs]
        n = math.prod(sizes)
        for cell in range(n):
            idx, rem = [], cell
            for s in reversed(sizes):
                idx.append(rem % s)
                rem //= s
            idx.reverse()
            ante = {v.name: (v.terms[i], ()) for v, i in zip(spec.inputs, idx)}
            cons = {}
            for o in spec.outputs:
                c = grid[o.name][cell]
                k = o.labels.index(c) if isinstance(c, str) and c.lower() != "none" else (-1 if isinstance(c, str) else c)
                if k >= 0:
                    cons[o.name] = (k, ())
            yield ante, "and", 1.0, cons
        return
    for rule in spec.rules:
        ante = {}
        for var, term in rule.if_.items():
            t = term.strip()
            if t.lower() == "any":
                continue
            hedges, t = _value(t)
            v = next((v for v in spec.inputs if v.name == var), None)
            if v is None:  # a chained output: (output name, term index) instead of a term
                o = next(o for o in spec.outputs if o.name == var)
                ante[var] = ((var, o.labels.index(t) if t is not None else 0), hedges)
                continue
            ante[var] = (v.terms[0] if t is None else next(tt for tt in v.terms if tt.name == t), hedges)
        cons = {}
        for var, term in rule.then.items():
            o = next(o for o in spec.outputs if o.name == var)
            hedges, t = _value(term)
            cons[var] = (o.labels.index(t), hedges)
        yield ante, rule.connective, rule.weight, cons


def _centre(t: TermSpec) -> float:
    p = t.params
    mid = {"tri": (1,), "trap": (1, 2), "gauss": (1,), "gbell": (2,), "sigmoid": (1,), "gauss2": (1, 3),
           "dsigmoid": (1, 3), "psigmoid": (1, 3), "pishape": (1, 2), "sshape": (0, 1), "zshape": (0, 1),
           "ramp": (0, 1), "rectangle": (0, 1), "concave": (1,), "sigdiff": (0, 3), "cosine": (0,),
           "spike": (0,), "binary": (0,)}[t.type]
    return sum(p[i] for i in mid) / len(mid)


def _fire(spec: FisSpec, x) -> tuple[dict[str, float], list[tuple[dict[str, float], dict[str, int]]]]:
    """(inputs by name after clipping, [({output: rule strength incl. weight and that conclusion's hedges},
    {output: term index})])."""
    xs = {}
    for v, xv in zip(spec.inputs, x):
        xv = float(xv)
        if spec.clip_inputs:
            xv = min(max(xv, v.range[0]), v.range[1])
        xs[v.name] = xv
    rules = list(_rules(spec))
    levels = rule_levels(spec)
    fired: list = [None] * len(rules)
    for lev in range(max(levels, default=0) + 1):  # rules reading outputs after the rules concluding them
        for r, (ante, conn, weight, cons) in enumerate(rules):
            if levels[r] != lev:
                continue
            vals = []
            for var, (term, hedges) in ante.items():
                if isinstance(term, tuple):  # an output term's activation from the lower-level rules
                    o = next(o for o in spec.outputs if o.name == var)
                    m = 0.0
                    for q in range(len(rules)):
                        if levels[q] < lev and fired[q][1].get(var) == term[1]:
                            m = ref_snorm(spec.output_aggregation(o), m, fired[q][0][var])
                    vals.append(_hedged(hedges, m))
                    continue
                m = formula_value(term.formula, {**xs, "x": xs[var]}) if term.type == "function" else mu(term, xs[var])
                vals.append(_hedged(hedges, m))
            inputs = [v for (var, _), v in zip(ante.items(), vals) if not isinstance(ante[var][0], tuple)]
            outs = [v for (var, _), v in zip(ante.items(), vals) if isinstance(ante[var][0], tuple)]
            if conn == "and":
                w = _fold(ref_tnorm, spec.and_, inputs + outs, 1.0)
            else:
                w = _fold(ref_snorm, spec.or_, inputs + outs, 0.0)
            fired[r] = ({o: _hedged(h, w * weight) for o, (k, h) in cons.items()}, {o: k for o, (k, h) in cons.items()})
    return xs, fired


def _aggregated(spec: FisSpec, o, rules, aggregation: str | None = None) -> tuple[list[float], list[float]]:
    """Output grid and aggregated Mamdani set of output ``o`` for ``rules`` [(strength, term index)]."""
    lo, hi = o.range
    n = spec.output_resolution(o)
    # the grid exactly as numpy.linspace builds it (start + i * step, last point = stop), so that a membership
    # corner falling between two grid points is seen on the same side by both evaluators
    step = (hi - lo) / (n - 1)
    ys = [lo + i * step for i in range(n - 1)] + [hi]
    aggregation = aggregation or spec.aggregation
    g = []
    for y in ys:
        agg = 0.0
        for w, k in rules:
            agg = ref_snorm(aggregation, agg, ref_tnorm(spec.implication, w, mu(o.terms[k], y)))
        g.append(agg)
    return ys, g


def defuzz_grid(d: str, ys: list[float], g: list[float], half: float = 0.5, at_max: float = 1e-12) -> float | None:
    """Defuzzify a set sampled on grid ``ys``; None when it is empty. ``half`` (bisector: first point where the
    running sum reaches ``half`` of the total) and ``at_max`` (mom/som/lom: points within this relative
    distance of the maximum) let tests move the tie-breaking thresholds."""
    area = sum(g)
    if area <= 0:
        return None
    if d == "centroid":
        return sum(y * gi for y, gi in zip(ys, g)) / area
    if d == "bisector":
        acc = 0.0
        for y, gi in zip(ys, g):
            acc += gi
            if acc >= half * area:
                return y
        return ys[-1]
    gmax = max(g)
    at = [y for y, gi in zip(ys, g) if gi >= gmax * (1 - at_max)]
    return {"mom": sum(at) / len(at), "som": at[0], "lom": at[-1]}[d]


def aggregated_sets(spec: FisSpec, x) -> list[tuple[list[float], list[float]] | None]:
    """Per output, the (grid, aggregated set) that a grid defuzzifier sees (None for Sugeno/wtaver)."""
    xs, fired = _fire(spec, x)
    out = []
    for o in spec.outputs:
        rules = [(w[o.name], cons[o.name]) for w, cons in fired if o.name in cons]
        kind, d = spec.output_kind(o), spec.output_defuzz(o)
        out.append(None if kind != "mamdani" or d == "wtaver" else _aggregated(spec, o, rules, spec.output_aggregation(o)))
    return out


def _z(spec: FisSpec, t: TermSpec, xs: dict[str, float]) -> float:
    """A Sugeno term's crisp consequent."""
    if t.type == "constant":
        return t.params[0]
    if t.type == "function":
        return formula_value(t.formula, xs)
    return sum(a * xs[v.name] for a, v in zip(t.params, spec.inputs)) + t.params[-1]


def _grouped(o, rules, aggregation: str) -> list[float]:
    """Per-term activation: each term's rules' strengths folded with the aggregation s-norm from 0 (a sum
    and probor keep this evaluator's old per-term sum for Mamdani wtaver, see evaluate._term_activations)."""
    acts = [0.0] * len(o.terms)
    for w, k in rules:
        acts[k] = ref_snorm(aggregation, acts[k], w)
    return acts


def _weighted(spec: FisSpec, o, kind: str, d: str, rules, xs) -> float | None:
    """Sugeno / Tsukamoto output value (None when no rule fires)."""
    if kind == "sugeno" and not spec.group_terms:
        pairs = [(w, _z(spec, o.terms[k], xs)) for w, k in rules]
    else:
        acts = _grouped(o, rules, spec.output_aggregation(o))
        pairs = []
        for a, t in zip(acts, o.terms):
            if a > 0:
                if kind == "sugeno":
                    pairs.append((a, _z(spec, t, xs)))
                else:  # the x where the term reaches a, inside the range (a sigmoid reaches 1 only at infinity)
                    z = BY_NAME[t.type].tsukamoto[2](list(t.params), min(a, 1.0))  # a sum may exceed 1
                    pairs.append((a, min(max(z, o.range[0]), o.range[1])))
    den = sum(w for w, _ in pairs)
    if not den > 0:
        return None
    num = sum(w * z for w, z in pairs)
    return num if d == "wtsum" else num / den


def evaluate_scalar(spec: FisSpec, x: list[float] | tuple[float, ...]) -> list[float]:
    """One input vector -> one output vector, by loops over rules and a grid of ``resolution`` points."""
    xs, fired = _fire(spec, x)
    done: dict[str, float] = {}  # outputs computed so far: formulas may read them (output_order)
    for k in output_order(spec):
        o = spec.outputs[k]
        rules = [(w[o.name], cons[o.name]) for w, cons in fired if o.name in cons]
        kind, d, agg = spec.output_kind(o), spec.output_defuzz(o), spec.output_aggregation(o)
        if kind != "mamdani":
            value = _weighted(spec, o, kind, d, rules, {**xs, **done})
        elif d == "wtaver":
            acts = _grouped(o, rules, "sum" if agg in ("sum", "probor") else agg)
            den = sum(acts)
            value = None if den <= 0 else sum(a * _centre(t) for a, t in zip(acts, o.terms)) / den
        else:
            ys, g = _aggregated(spec, o, rules, agg)
            value = defuzz_grid(d, ys, g)
        done[o.name] = o.default_value if value is None else value
    return [done[o.name] for o in spec.outputs]
