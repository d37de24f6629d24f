"""Hypothesis strategies for random valid FIS specs, inputs and per-individual parameters.

Reusable by any test that needs a FIS::

    from tests.strategies import fis_specs, fis_inputs, fis_params, spec_with_params

    @given(data=st.data())
    def test_x(data):
        spec = data.draw(fis_specs(kind="mamdani", rules="explicit"))
        x = data.draw(fis_inputs(spec, n=5))                   # (n, n_in) float array
        params = data.draw(fis_params(compile_fis(spec), P=3))  # FisParams with P = 3
        spec_1 = spec_with_params(spec, params, 1)              # the FisSpec of individual 1

Every knob takes a value or a tuple of allowed values. MF points are drawn on a lattice of ``lattice``
steps per variable range (plus up to 20 % outside it) so that corners coincide with lattice inputs and a
peer's grid universe can contain them exactly. Names are ``x0, x1, ...`` (inputs), ``y0, ...`` (outputs) and
``T0, T1, ...`` (terms).
"""

from __future__ import annotations

import math
from typing import Any, Sequence

import numpy as np
from hypothesis import strategies as st

from gfstool.fis.compiled import CompiledFis, FisParams
from gfstool.fis.membership import NAMES
from gfstool.spec.fis import N_PARAMS, FisSpec, RuleGrid

INPUT_SHAPES = ("tri", "trap", "gauss", "gbell", "sigmoid")
MAMDANI_OUTPUT_SHAPES = ("tri", "trap", "gauss", "gbell", "sigmoid")
SUGENO_OUTPUT_SHAPES = ("constant", "linear")
MAMDANI_DEFUZZ = ("centroid", "bisector", "mom", "som", "lom", "wtaver")
SUGENO_DEFUZZ = ("wtaver", "wtsum")
#: every fuzzy MF type of the registry (the defaults above keep the five older ones, so that existing tests
#: draw the examples they always drew)
ALL_SHAPES = ("tri", "trap", "gauss", "gbell", "sigmoid", "gauss2", "dsigmoid", "psigmoid", "pishape", "sshape",
              "zshape", "ramp", "concave", "cosine", "discrete", "rectangle", "spike", "binary", "sigdiff")
MONOTONIC_SHAPES = ("ramp", "sshape", "zshape", "concave", "sigmoid")
ALL_TNORMS = ("min", "prod", "bounded_difference", "drastic", "einstein", "hamacher", "nilpotent_min")
ALL_SNORMS = ("max", "probor", "bounded_sum", "drastic_sum", "einstein_sum", "hamacher_sum", "nilpotent_max",
              "normalized_sum", "sum")
ALL_AGGREGATIONS = ("max", "sum", "probor", "bounded_sum", "drastic_sum", "einstein_sum", "hamacher_sum",
                    "nilpotent_max", "normalized_sum")
WIDTHS = (0.3, 1.0, 2.0, 5.0, 12.0, 100.1)


def _choice(value: Any) -> st.SearchStrategy:
    """A fixed value, a tuple/list of allowed values, or a strategy."""
    if isinstance(value, st.SearchStrategy):
        return value
    if isinstance(value, (tuple, list)):
        return st.sampled_from(list(value))
    return st.just(value)


def _int_range(value: int | tuple[int, int]) -> st.SearchStrategy[int]:
    if isinstance(value, tuple):
        return st.integers(value[0], value[1])
    return st.just(value)


@st.composite
def ranges(draw, lattice: int = 100) -> tuple[float, float]:
    """A variable range [lo, hi]."""
    lo = draw(st.integers(-20, 20)) * 0.5
    width = draw(st.sampled_from(WIDTHS))
    return (lo, lo + width)


def _lattice_point(draw, lo: float, hi: float, lattice: int, k_lo: int | None = None, k_hi: int | None = None) -> int:
    ext = lattice // 5
    return draw(st.integers(-ext if k_lo is None else k_lo, lattice + ext if k_hi is None else k_hi))


@st.composite
def term_params(draw, shape: str, rng: tuple[float, float], n_inputs: int = 1, lattice: int = 100,
                inside: bool = False) -> list[float]:
    """Valid parameters of one term of ``shape`` on variable range ``rng``.

    ``inside``: tri/trap corners and centres stay within the range (peers that sample only the range).
    """
    lo, hi = rng
    w = hi - lo
    step = w / lattice
    kl, kh = (0, lattice) if inside else (None, None)

    def pt(k: int) -> float:
        return lo + k * step

    if shape in ("tri", "trap"):
        n = 3 if shape == "tri" else 4
        ks = sorted(draw(st.lists(st.integers(-(lattice // 5) if kl is None else kl,
                                              lattice + lattice // 5 if kh is None else kh),
                                  min_size=n, max_size=n)))
        if ks[0] == ks[-1]:  # zero width is invalid: widen
            if ks[-1] < (lattice if inside else lattice + lattice // 5):
                ks[-1] += 1
            else:
                ks[0] -= 1
        return [pt(k) for k in ks]
    if shape == "gauss":
        sigma = w * draw(st.sampled_from([0.03, 0.08, 0.15, 0.3, 0.6]))
        return [sigma, pt(_lattice_point(draw, lo, hi, lattice, kl, kh))]
    if shape == "gbell":
        a = w * draw(st.sampled_from([0.05, 0.1, 0.2, 0.4]))
        b = draw(st.sampled_from([0.5, 1.0, 2.0, 3.5]))
        return [a, b, pt(_lattice_point(draw, lo, hi, lattice, kl, kh))]
    if shape == "sigmoid":
        slope = draw(st.sampled_from([-40.0, -8.0, -2.0, 2.0, 8.0, 40.0])) / w
        return [slope, pt(_lattice_point(draw, lo, hi, lattice, kl, kh))]
    if shape in _MORE:
        return _MORE[shape](draw, lambda: pt(_lattice_point(draw, lo, hi, lattice, kl, kh)), w)
    if shape == "constant":
        return [pt(_lattice_point(draw, lo, hi, lattice, 0, lattice))]
    if shape == "linear":
        coefs = draw(st.lists(st.sampled_from([-2.0, -1.0, -0.5, 0.0, 0.25, 1.0, 3.0]),
                              min_size=n_inputs, max_size=n_inputs))
        return coefs + [pt(_lattice_point(draw, lo, hi, lattice, 0, lattice))]
    raise ValueError(shape)


def _two_sorted(draw, point, strict=True):
    a, b = sorted([point(), point()])
    if strict and a == b:
        b = a + 1e-3
    return [a, b]


def _slope(draw, w):
    return draw(st.sampled_from([-40.0, -8.0, -2.0, 2.0, 8.0, 40.0])) / w


def _width(draw, w):
    return w * draw(st.sampled_from([0.03, 0.08, 0.15, 0.3, 0.6, 1.2]))


def _discrete(draw, point, w):
    n = draw(st.integers(1, 6))
    xs = sorted(point() for _ in range(n))
    ys = [draw(st.sampled_from([0.0, 0.25, 0.5, 1.0])) for _ in range(n)]
    return [v for pair in zip(xs, ys) for v in pair]


def _ramp(draw, point, w):
    a, b = _two_sorted(draw, point)
    return [a, b] if draw(st.booleans()) else [b, a]


#: parameters of the registry's further MF types: draw(point) gives a lattice point, w the range width
_MORE = {
    "gauss2": lambda draw, point, w: [_width(draw, w), point(), _width(draw, w), point()],
    "dsigmoid": lambda draw, point, w: [_slope(draw, w), point(), _slope(draw, w), point()],
    "psigmoid": lambda draw, point, w: [_slope(draw, w), point(), _slope(draw, w), point()],
    "sigdiff": lambda draw, point, w: [point(), _slope(draw, w), _slope(draw, w), point()],
    "pishape": lambda draw, point, w: _two_sorted(draw, point) + _two_sorted(draw, point),
    "sshape": lambda draw, point, w: _two_sorted(draw, point),
    "zshape": lambda draw, point, w: _two_sorted(draw, point),
    "ramp": _ramp,
    "concave": lambda draw, point, w: [point(), point()],
    "cosine": lambda draw, point, w: [point(), _width(draw, w)],
    "spike": lambda draw, point, w: [point(), _width(draw, w)],
    "rectangle": lambda draw, point, w: [point(), point()],
    "binary": lambda draw, point, w: [point(), point()],
    "discrete": _discrete,
}


@st.composite
def variables(draw, prefix: str, index: int, shapes: Sequence[str], n_terms, n_inputs: int = 1,
              lattice: int = 100, inside: bool = False, with_default: bool = False) -> dict:
    rng = draw(ranges(lattice))
    k = draw(_int_range(n_terms))
    terms = []
    for j in range(k):
        shape = draw(st.sampled_from(list(shapes)))
        terms.append({"name": f"T{j}", "type": shape,
                      "params": draw(term_params(shape, rng, n_inputs, lattice, inside))})
    var: dict[str, Any] = {"name": f"{prefix}{index}", "range": list(rng), "terms": terms}
    if with_default and draw(st.booleans()):
        var["default"] = rng[0] + draw(st.integers(0, 4)) * 0.25 * (rng[1] - rng[0])
    return var


def _rule_text(rule: dict) -> str:
    joiner = f" {rule['connective']} "
    ante = joiner.join(f"{v} is {t}" for v, t in rule["if"].items())
    cons = " and ".join(f"{v} is {t}" for v, t in rule["then"].items())
    text = f"if {ante} then {cons}"
    if rule["weight"] != 1.0:
        text += f" with {rule['weight']!r}"
    return text


@st.composite
def explicit_rules(draw, inputs: list[dict], outputs: list[dict], n_rules=(1, 8), allow_not: bool = True,
                   allow_or: bool = True, allow_weights: bool = True, allow_any: bool = True,
                   as_text: bool | None = None) -> list:
    """A list of explicit rules (mappings, some as text strings unless ``as_text`` fixes it)."""
    rules = []
    for _ in range(draw(_int_range(n_rules))):
        ante: dict[str, str] = {}
        for v in inputs:
            if allow_any and draw(st.integers(0, 3)) == 0:
                if draw(st.booleans()):
                    ante[v["name"]] = "any"
                continue
            term = draw(st.sampled_from([t["name"] for t in v["terms"]]))
            ante[v["name"]] = ("not " + term) if allow_not and draw(st.integers(0, 3)) == 0 else term
        if not any(t != "any" for t in ante.values()):
            v = draw(st.sampled_from(inputs))
            ante[v["name"]] = draw(st.sampled_from([t["name"] for t in v["terms"]]))
        outs = draw(st.lists(st.sampled_from(range(len(outputs))), min_size=1, max_size=len(outputs), unique=True))
        then = {outputs[o]["name"]: draw(st.sampled_from([t["name"] for t in outputs[o]["terms"]])) for o in sorted(outs)}
        conn = draw(st.sampled_from(["and", "or"])) if allow_or else "and"
        weight = draw(st.sampled_from([1.0, 1.0, 0.75, 0.5, 0.1, 0.0])) if allow_weights else 1.0
        rule = {"if": ante, "then": then, "connective": conn, "weight": weight}
        text = draw(st.booleans()) if as_text is None else as_text
        if text and "any" not in ante.values():
            rules.append(_rule_text(rule))
        else:
            rules.append(rule)
    return rules


@st.composite
def fis_dicts(draw, *, kind=("mamdani", "sugeno"), n_inputs=(1, 3), n_outputs=(1, 2), n_terms=(1, 4),
              input_shapes: Sequence[str] = INPUT_SHAPES, output_shapes: Sequence[str] | None = None,
              rules=("grid", "explicit"), and_=("min", "prod"), or_=("max", "probor"), implication=("min", "prod"),
              aggregation=("max", "sum", "probor"), defuzzification=None, resolution=(11, 301),
              exact_centroid=(False, True), clip_inputs=(True, False), allow_not: bool = True,
              allow_or: bool = True, allow_weights: bool = True, allow_any: bool = True,
              allow_empty_cells: bool = True, max_cells: int = 64, lattice: int = 100,
              inside: bool = False, n_rules=(1, 8)) -> dict:
    """The plain-data (YAML-like) form of a random valid FIS; ``fis_specs`` validates it."""
    kind = draw(_choice(kind))
    sugeno = kind == "sugeno"
    if output_shapes is None:
        output_shapes = SUGENO_OUTPUT_SHAPES if sugeno else MAMDANI_OUTPUT_SHAPES
    n_in = draw(_int_range(n_inputs))
    n_out = draw(_int_range(n_outputs))
    inputs = [draw(variables("x", i, input_shapes, n_terms, lattice=lattice, inside=inside)) for i in range(n_in)]
    while math.prod(len(v["terms"]) for v in inputs) > max_cells:
        v = max(inputs, key=lambda v: len(v["terms"]))
        v["terms"].pop()
    outputs = [draw(variables("y", o, output_shapes, n_terms, n_inputs=n_in, lattice=lattice, inside=inside,
                              with_default=True)) for o in range(n_out)]
    rule_kind = draw(_choice(rules))
    if rule_kind == "grid":
        n_cells = math.prod(len(v["terms"]) for v in inputs)
        grid = {}
        for o in outputs:
            low = -1 if allow_empty_cells else 0
            cells = draw(st.lists(st.integers(low, len(o["terms"]) - 1), min_size=n_cells, max_size=n_cells))
            # mix the three cell spellings: index, term name, 'none'
            spelled: list[Any] = []
            for c in cells:
                style = draw(st.integers(0, 2))
                spelled.append(c if style == 0 else ("none" if c < 0 else o["terms"][c]["name"]))
            grid[o["name"]] = spelled
        rules_data: Any = {"grid": grid if n_out > 1 or draw(st.booleans()) else grid[outputs[0]["name"]]}
    else:
        rules_data = draw(explicit_rules(inputs, outputs, n_rules, allow_not, allow_or, allow_weights, allow_any))
    if defuzzification is None:
        defuzzification = SUGENO_DEFUZZ if sugeno else MAMDANI_DEFUZZ
    return {
        "name": "random",
        "type": kind,
        "and": draw(_choice(and_)),
        "or": draw(_choice(or_)),
        "implication": draw(_choice(implication)),
        "aggregation": draw(_choice(aggregation)),
        "defuzzification": draw(_choice(defuzzification)),
        "resolution": draw(_int_range(resolution)),
        "exact_centroid": draw(_choice(exact_centroid)),
        "clip_inputs": draw(_choice(clip_inputs)),
        "inputs": inputs,
        "outputs": outputs,
        "rules": rules_data,
    }


@st.composite
def fis_specs(draw, **kwargs) -> FisSpec:
    """A random valid ``FisSpec``; keyword arguments as ``fis_dicts``."""
    return FisSpec.model_validate(draw(fis_dicts(**kwargs)))


@st.composite
def fis_inputs(draw, spec: FisSpec, n=(1, 6), outside: bool = True, lattice: int = 100) -> np.ndarray:
    """Input points ``(n, n_in)``: lattice points (which hit MF corners exactly) and arbitrary floats, up to
    25 % outside each range when ``outside``."""
    count = draw(_int_range(n))
    rows = []
    for _ in range(count):
        row = []
        for v in spec.inputs:
            lo, hi = v.range
            w = hi - lo
            ext = 0.25 * w if outside else 0.0
            if draw(st.booleans()):
                k = draw(st.integers(-lattice // 4 if outside else 0, lattice + (lattice // 4 if outside else 0)))
                row.append(lo + k * w / lattice)
            else:
                row.append(draw(st.floats(lo - ext, hi + ext, allow_nan=False, allow_infinity=False)))
        rows.append(row)
    return np.array(rows, dtype=float).reshape(count, len(spec.inputs))


@st.composite
def fis_params(draw, compiled: CompiledFis, P=(1, 4), vary_cons: bool = True, lattice: int = 100) -> FisParams:
    """``FisParams`` for P individuals of ``compiled``'s structure: every MF re-drawn (same type, valid
    parameters) and, if ``vary_cons``, every consequent re-drawn (explicit rules keep at least one)."""
    P = draw(_int_range(P))
    spec = compiled.spec
    n_in = compiled.n_in
    grid = isinstance(spec.rules, RuleGrid)
    ip, op, cons = compiled.params(P)
    for p in range(P):
        m = 0
        for v in spec.inputs:
            for t in v.terms:
                vals = draw(_redraw(t, v.range, n_in, lattice))
                ip[p, m] = np.nan if t.type == "discrete" else 0.0
                ip[p, m, :len(vals)] = vals
                m += 1
        m = 0
        for v in spec.outputs:
            for t in v.terms:
                vals = draw(_redraw(t, v.range, n_in, lattice))
                op[p, m] = np.nan if t.type == "discrete" else 0.0
                if t.type == "constant":
                    op[p, m, -1] = vals[0]
                else:
                    op[p, m, :len(vals)] = vals
                m += 1
        if vary_cons:
            sizes = compiled.out_sizes
            for r in range(compiled.n_rules):
                row = [draw(st.integers(-1, int(k) - 1)) for k in sizes]
                if not grid and all(c < 0 for c in row):
                    o = draw(st.integers(0, compiled.n_out - 1))
                    row[o] = draw(st.integers(0, int(sizes[o]) - 1))
                cons[p, r] = row
    return FisParams(ip, op, cons)


@st.composite
def _redraw(draw, t, rng, n_in: int, lattice: int) -> list[float]:
    """New parameters for term t of the same type (a discrete term keeps its number of points)."""
    if t.type != "discrete":
        return draw(term_params(t.type, rng, n_in, lattice))
    lo, hi = rng
    n = len(t.params) // 2
    xs = sorted(lo + k * (hi - lo) / lattice for k in draw(st.lists(st.integers(-lattice // 5, lattice + lattice // 5),
                                                                   min_size=n, max_size=n)))
    ys = draw(st.lists(st.sampled_from([0.0, 0.25, 0.5, 1.0]), min_size=n, max_size=n))
    return [v for pair in zip(xs, ys) for v in pair]


def _n_params(t: dict, row: np.ndarray) -> int:
    if t["type"] == "discrete":
        return len(t["params"])
    return N_PARAMS[t["type"]]


def spec_with_params(spec: FisSpec, params: FisParams, p: int) -> FisSpec:
    """The FisSpec of individual ``p``: ``spec`` with its MF parameters and consequents replaced."""
    data = spec.model_dump(by_alias=True)
    n_in = len(spec.inputs)
    m = 0
    for v in data["inputs"]:
        for t in v["terms"]:
            k = _n_params(t, params.in_params[p, m])
            t["params"] = [float(a) for a in params.in_params[p, m, :k]]
            m += 1
    m = 0
    for v in data["outputs"]:
        for t in v["terms"]:
            row = params.out_params[p, m]
            if t["type"] == "constant":
                t["params"] = [float(row[-1])]
            elif t["type"] == "linear":
                t["params"] = [float(a) for a in row[:n_in + 1]]
            else:
                k = _n_params(t, row)
                t["params"] = [float(a) for a in row[:k]]
            m += 1
    cons = params.cons[p]
    if isinstance(spec.rules, RuleGrid):
        data["rules"] = {"grid": {o["name"]: [int(c) for c in cons[:, j]] for j, o in enumerate(data["outputs"])}}
    else:
        for r, rule in enumerate(data["rules"]):
            rule["then"] = {o["name"]: o["terms"][int(cons[r, j])]["name"]
                            for j, o in enumerate(data["outputs"]) if cons[r, j] >= 0}
    return FisSpec.model_validate(data)


__all__ = ["INPUT_SHAPES", "MAMDANI_DEFUZZ", "SUGENO_DEFUZZ", "fis_dicts", "fis_specs", "fis_inputs", "fis_params",
           "spec_with_params", "term_params", "explicit_rules", "NAMES"]
