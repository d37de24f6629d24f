"""A slow, obviously-correct scalar FIS evaluator, straight from the textbook definitions. Tests only.

It reads the FisSpec directly (not the compiled arrays) so that it shares no code with the fast paths.
"""

from __future__ import annotations

import math

from gfstool.spec.fis import FisSpec, RuleGrid, TermSpec


def mu(term: TermSpec, x: float) -> float:
    p = term.params
    if term.type in ("tri", "trap"):
        a, b, c, d = (p[0], p[1], p[1], p[2]) if term.type == "tri" else tuple(p)
        if x < a or x > d:
            return 0.0
        if x < b:
            return (x - a) / (b - a)
        if x <= c:
            return 1.0
        return (d - x) / (d - c)
    if term.type == "gauss":
        z = (x - p[1]) / p[0]
        return 0.0 if abs(z) > 1e150 else math.exp(-0.5 * z * z)  # z * z would overflow (OverflowError)
    if term.type == "gbell":
        try:
            return 1.0 / (1.0 + abs((x - p[2]) / p[0]) ** (2 * p[1]))
        except OverflowError:  # the power overflows: mu underflows to 0
            return 0.0
    if term.type == "sigmoid":
        z = -p[0] * (x - p[1])
        return 0.0 if z > 700 else 1.0 / (1.0 + math.exp(z))
    raise ValueError(term.type)


def _rules(spec: FisSpec):
    """Yield (antecedent {input: (term, negated)}, connective, weight, consequents {output: term index})."""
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
            ante = {v.name: (v.terms[i], False) for v, i in zip(spec.inputs, idx)}
            cons = {}
            for o in spec.outputs:
                c = grid[o.name][cell]
                k = o.labels.index(c) if isinstance(c, str) and c.lower() != "none" else (-1 if isinstance(c, str) else c)
                if k >= 0:
                    cons[o.name] = k
            yield ante, "and", 1.0, cons
        return
    for rule in spec.rules:
        ante = {}
        for var, term in rule.if_.items():
            t = term.strip()
            if t.lower() == "any":
                continue
            negated = t.lower().startswith("not ")
            if negated:
                t = t[4:].strip()
            v = next(v for v in spec.inputs if v.name == var)
            ante[var] = (next(tt for tt in v.terms if tt.name == t), negated)
        cons = {}
        for var, term in rule.then.items():
            o = next(o for o in spec.outputs if o.name == var)
            cons[var] = o.labels.index(term)
        yield ante, rule.connective, rule.weight, cons


def _centre(t: TermSpec) -> float:
    p = t.params
    return {"tri": lambda: p[1], "trap": lambda: 0.5 * (p[1] + p[2]), "gauss": lambda: p[1],
            "gbell": lambda: p[2], "sigmoid": lambda: p[1]}[t.type]()


def _fire(spec: FisSpec, x) -> tuple[dict[str, float], list[tuple[float, dict[str, int]]]]:
    """(inputs by name after clipping, [(rule strength incl. weight, consequents)])."""
    xs = {}
    for v, xv in zip(spec.inputs, x):
        xv = float(xv)
        if spec.clip_inputs:
            xv = min(max(xv, v.range[0]), v.range[1])
        xs[v.name] = xv
    fired = []
    for ante, conn, weight, cons in _rules(spec):
        vals = []
        for var, (term, negated) in ante.items():
            m = mu(term, xs[var])
            vals.append(1.0 - m if negated else m)
        if conn == "and":
            w = min(vals) if spec.and_ == "min" else math.prod(vals)
        else:
            if spec.or_ == "max":
                w = max(vals)
            else:
                w = 0.0
                for v in vals:
                    w = w + v - w * v
        fired.append((w * weight, cons))
    return xs, fired


def _aggregated(spec: FisSpec, o, rules) -> tuple[list[float], list[float]]:
    """Output grid and aggregated Mamdani set of output ``o`` for ``rules`` [(strength, term index)]."""
    lo, hi = o.range
    n = spec.resolution
    # the grid exactly as numpy.linspace builds it (start + i * step, last point = stop), so that a membership
    # corner falling between two grid points is seen on the same side by both evaluators
    step = (hi - lo) / (n - 1)
    ys = [lo + i * step for i in range(n - 1)] + [hi]
    g = []
    for y in ys:
        agg = 0.0
        for w, k in rules:
            m = mu(o.terms[k], y)
            v = min(w, m) if spec.implication == "min" else w * m
            if spec.aggregation == "max":
                agg = max(agg, v)
            elif spec.aggregation == "sum":
                agg += v
            else:
                agg = agg + v - agg * v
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
        rules = [(w, cons[o.name]) for w, cons in fired if o.name in cons]
        out.append(None if spec.type == "sugeno" or spec.defuzzification == "wtaver" else _aggregated(spec, o, rules))
    return out


def evaluate_scalar(spec: FisSpec, x: list[float] | tuple[float, ...]) -> list[float]:
    """One input vector -> one output vector, by loops over rules and a grid of ``resolution`` points."""
    xs, fired = _fire(spec, x)
    out = []
    for o in spec.outputs:
        rules = [(w, cons[o.name]) for w, cons in fired if o.name in cons]
        if spec.type == "sugeno":
            num = den = 0.0
            for w, k in rules:
                t = o.terms[k]
                z = t.params[0] if t.type == "constant" else sum(a * xs[v.name] for a, v in zip(t.params, spec.inputs)) + t.params[-1]
                num += w * z
                den += w
            if den <= 0:
                out.append(o.default_value)
            else:
                out.append(num if spec.defuzzification == "wtsum" else num / den)
            continue
        if spec.defuzzification == "wtaver":
            acts = [0.0] * len(o.terms)
            for w, k in rules:
                acts[k] = max(acts[k], w) if spec.aggregation == "max" else acts[k] + w
            den = sum(acts)
            out.append(o.default_value if den <= 0 else sum(a * _centre(t) for a, t in zip(acts, o.terms)) / den)
            continue
        ys, g = _aggregated(spec, o, rules)
        value = defuzz_grid(spec.defuzzification, ys, g)
        out.append(o.default_value if value is None else value)
    return out
