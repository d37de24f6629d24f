"""Build the equivalent scikit-fuzzy and pyfuzzylite engines of a FisSpec (tests and bench/bench_fis.py).

Conventions that differ and how the builders bridge them:
- scikit-fuzzy: universes are grids (``n_universe`` points over each range). Input memberships are linearly
  interpolated on the input grid (exact for tri/trap corners on the grid); the output set is the piecewise-
  linear interpolant on the output grid, upsampled at the cut levels, and its centroid is integrated exactly.
  Implication is always min and terms are combined with max (a consequent's ``accumulation_method`` only
  combines rules of the same term), so only min/max Mamdani FISs are expressible. Weights: ``term % w``.
  When nothing fires it raises; callers skip such points.
- pyfuzzylite: MFs are exact; integral defuzzifiers sample ``resolution`` midpoints of the range. Weighted
  defuzzifiers first group the rules of one term with the output's aggregation operator, so a Sugeno FIS
  is built with ``UnboundedSum`` aggregation to get MATLAB's (and gfstool's) per-rule sum.
"""

from __future__ import annotations

import math
from functools import reduce
from typing import Any

import numpy as np

from gfstool.spec.fis import FisSpec, RuleGrid


def rules_of(spec: FisSpec) -> list[tuple[dict[str, tuple[str, bool]], str, float, dict[str, str]]]:
    """(antecedent {input: (term, negated)}, connective, weight, consequents {output: term}); grid expanded,
    'any' dropped, rules without a consequent dropped."""
    out = []
    if isinstance(spec.rules, RuleGrid):
        grid = spec.rules.grid if isinstance(spec.rules.grid, dict) else {spec.outputs[0].name: spec.rules.grid}
        sizes = [len(v.terms) for v in spec.inputs]
        for cell, idx in enumerate(np.ndindex(*sizes)):
            cons = {}
            for o in spec.outputs:
                c = grid[o.name][cell]
                k = -1 if (isinstance(c, str) and c.lower() == "none") else (o.labels.index(c) if isinstance(c, str) else c)
                if k >= 0:
                    cons[o.name] = o.terms[k].name
            if cons:
                out.append(({v.name: (v.terms[i].name, False) for v, i in zip(spec.inputs, idx)}, "and", 1.0, cons))
        return out
    for r in spec.rules:
        ante = {}
        for var, term in r.if_.items():
            t = term.strip()
            if t.lower() == "any":
                continue
            neg = t.lower().startswith("not ")
            ante[var] = (t[4:].strip() if neg else t, neg)
        out.append((ante, r.connective, r.weight, dict(r.then)))
    return out


# ---------------------------------------------------------------- pyfuzzylite
def _fl_term(fl, t, engine) -> Any:
    p = t.params
    if t.type == "tri":
        return fl.Triangle(t.name, *p)
    if t.type == "trap":
        return fl.Trapezoid(t.name, *p)
    if t.type == "gauss":
        return fl.Gaussian(t.name, p[1], p[0])
    if t.type == "gbell":
        return fl.Bell(t.name, p[2], p[0], p[1])
    if t.type == "sigmoid":
        return fl.Sigmoid(t.name, p[1], p[0])
    if t.type == "constant":
        return fl.Constant(t.name, p[0])
    if t.type == "linear":
        return fl.Linear(t.name, list(p), engine)
    raise ValueError(t.type)


def to_fuzzylite(spec: FisSpec, resolution: int = 2000):
    """A pyfuzzylite Engine equivalent to ``spec`` (integral defuzzifiers sample ``resolution`` midpoints)."""
    import fuzzylite as fl

    eng = fl.Engine(name=spec.name)
    sugeno = spec.type == "sugeno"
    for v in spec.inputs:
        iv = fl.InputVariable(name=v.name, minimum=v.range[0], maximum=v.range[1], lock_range=spec.clip_inputs)
        iv.terms = [_fl_term(fl, t, eng) for t in v.terms]
        eng.input_variables.append(iv)
    agg = {"max": fl.Maximum, "sum": fl.UnboundedSum, "probor": fl.AlgebraicSum}[spec.aggregation]
    for v in spec.outputs:
        d = spec.defuzzification
        defuzz = {"centroid": lambda: fl.Centroid(resolution), "bisector": lambda: fl.Bisector(resolution),
                  "mom": lambda: fl.MeanOfMaximum(resolution), "som": lambda: fl.SmallestOfMaximum(resolution),
                  "lom": lambda: fl.LargestOfMaximum(resolution), "wtaver": lambda: fl.WeightedAverage(),
                  "wtsum": lambda: fl.WeightedSum()}[d]()
        ov = fl.OutputVariable(name=v.name, minimum=v.range[0], maximum=v.range[1], lock_range=False,
                               aggregation=fl.UnboundedSum() if sugeno else agg(), defuzzifier=defuzz,
                               default_value=v.default_value)
        ov.terms = [_fl_term(fl, t, eng) for t in v.terms]
        eng.output_variables.append(ov)
    rb = fl.RuleBlock(name="rules",
                      conjunction=fl.Minimum() if spec.and_ == "min" else fl.AlgebraicProduct(),
                      disjunction=fl.Maximum() if spec.or_ == "max" else fl.AlgebraicSum(),
                      implication=fl.Minimum() if spec.implication == "min" else fl.AlgebraicProduct(),
                      activation=fl.General())
    for ante, conn, w, cons in rules_of(spec):
        lhs = f" {conn} ".join(f"{var} is {'not ' if neg else ''}{t}" for var, (t, neg) in ante.items())
        rhs = " and ".join(f"{var} is {t}" for var, t in cons.items())
        rb.rules.append(fl.Rule.create(f"if {lhs} then {rhs} with {w!r}", eng))
    eng.rule_blocks.append(rb)
    return eng


def fuzzylite_eval(engine, spec: FisSpec, x: np.ndarray) -> np.ndarray:
    """x (B, n_in) -> (B, n_out), one vectorized ``process`` call."""
    for i, v in enumerate(spec.inputs):
        engine.input_variable(v.name).value = np.asarray(x[:, i], dtype=float)
    engine.process()
    # an output that no rule concludes keeps a scalar value (its default): broadcast it
    return np.column_stack([np.broadcast_to(np.atleast_1d(engine.output_variable(v.name).value), (x.shape[0],))
                            for v in spec.outputs])


# ---------------------------------------------------------------- scikit-fuzzy
def skfuzzy_supports(spec: FisSpec) -> bool:
    return (spec.type == "mamdani" and spec.implication == "min" and spec.aggregation == "max"
            and spec.defuzzification in ("centroid", "bisector", "mom", "som", "lom"))


def _sk_mf(fuzz, t, u: np.ndarray) -> np.ndarray:
    p = t.params
    if t.type == "tri":
        return fuzz.trimf(u, p)
    if t.type == "trap":
        return fuzz.trapmf(u, p)
    if t.type == "gauss":
        return fuzz.gaussmf(u, p[1], p[0])
    if t.type == "gbell":
        return fuzz.gbellmf(u, p[0], p[1], p[2])
    if t.type == "sigmoid":
        return fuzz.sigmf(u, p[1], p[0])
    raise ValueError(t.type)


def to_skfuzzy(spec: FisSpec, n_universe: int = 2001, n_input_universe: int | None = None):
    """A scikit-fuzzy ``ControlSystem`` equivalent to ``spec`` (see the module notes): output universes of
    ``n_universe`` points, input universes of ``n_input_universe`` (default the same). Input memberships are
    interpolated on the input grid, so MF corners off that grid (or MFs narrower than a few steps) are
    misread: give a grid that contains the corners."""
    if not skfuzzy_supports(spec):
        raise ValueError("scikit-fuzzy has min implication and max aggregation only (Mamdani)")
    import skfuzzy as fuzz
    from skfuzzy import control as ctrl

    ants, cons = {}, {}
    for v in spec.inputs:
        u = np.linspace(v.range[0], v.range[1], n_input_universe or n_universe)
        a = ctrl.Antecedent(u, v.name)
        for t in v.terms:
            a[t.name] = _sk_mf(fuzz, t, u)
        ants[v.name] = a
    for v in spec.outputs:
        u = np.linspace(v.range[0], v.range[1], n_universe)
        c = ctrl.Consequent(u, v.name, defuzzify_method=spec.defuzzification)
        for t in v.terms:
            c[t.name] = _sk_mf(fuzz, t, u)
        cons[v.name] = c
    and_f = np.fmin if spec.and_ == "min" else np.multiply
    or_f = np.fmax if spec.or_ == "max" else (lambda a, b: a + b - a * b)
    rules = []
    for ante, conn, w, then in rules_of(spec):
        terms = [(~ants[var][t]) if neg else ants[var][t] for var, (t, neg) in ante.items()]
        expr = reduce((lambda p, q: p & q) if conn == "and" else (lambda p, q: p | q), terms)
        rules.append(ctrl.Rule(expr, [cons[var][t] % w for var, t in then.items()], and_func=and_f, or_func=or_f))
    return ctrl.ControlSystem(rules)


def skfuzzy_eval(system, spec: FisSpec, x: np.ndarray) -> np.ndarray:
    """x (B, n_in) -> (B, n_out) one point at a time; NaN where scikit-fuzzy cannot defuzzify (nothing fired)
    or where an output has no rule at all."""
    from skfuzzy import control as ctrl

    out = np.full((x.shape[0], len(spec.outputs)), math.nan)
    used = {a.label for a in system.antecedents}  # an input no rule mentions is unknown to the system
    if not used:
        return out
    sim = ctrl.ControlSystemSimulation(system, clip_to_bounds=True, cache=False)
    for b in range(x.shape[0]):
        for i, v in enumerate(spec.inputs):
            if v.name in used:
                sim.input[v.name] = float(x[b, i])
        try:
            sim.compute()
        except (ValueError, AssertionError, KeyError):
            continue
        for o, v in enumerate(spec.outputs):
            if v.name in sim.output:
                out[b, o] = sim.output[v.name]
    return out
