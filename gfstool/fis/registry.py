"""The one registry of membership-function types and operators.

Every MF type is one ``MFType`` entry: its code (used by the compiled arrays and both kernels), parameter
names, numpy / numba / reference functions, its centre (weighted-average-of-centres defuzzification), the
Tsukamoto inverse when it is monotonic, its spec check, its genome repair rule and free-gene bounds, and
the name (and parameter order) each file format uses. Operators (t-norms, s-norms, defuzzifiers) are
``Operator`` entries with their per-format names. docs/fis.md lists both tables with each definition's
source, and says which files adding an entry touches.

Format keys: ``matlab`` (MATLAB .fis), ``octave`` (Octave fuzzy-logic-toolkit .fis names where they
differ), ``fll`` (fuzzylite FLL class), ``fcl`` (FCL keyword), ``fml`` (IEEE 1855), ``thesis``.
A format name maps to ``(name, order)``: the format's k-th parameter is the spec's ``params[order[k]]``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from gfstool.fis import mf_linear as L
from gfstool.fis import mf_smooth as S
from gfstool.fis import norms as N
from gfstool.genome import repair as R

Check = Callable[[list], "str | None"]


@dataclass(frozen=True)
class MFType:
    """One membership-function (or Sugeno consequent) type. ``params`` None: a variable count (discrete:
    x/y pairs; linear: n_inputs + 1 coefficients; function: a formula, no parameters)."""

    name: str
    code: int
    params: tuple[str, ...] | None
    np: Callable | None
    nb: Callable | None
    ref: Callable | None
    centre: Callable[[np.ndarray], np.ndarray] | None
    repair: Callable[[np.ndarray, float, float], np.ndarray]
    formats: dict[str, tuple[str, tuple[int, ...]]]
    formula: str
    source: str
    check: Check | None = None
    sugeno: bool = False
    tsukamoto: tuple[Callable, Callable, Callable] | None = None  # (numpy, numba, reference)
    free_bounds: Callable[[float, float], list[tuple[float, float]]] | None = None

    @property
    def n_params(self) -> int | None:
        return None if self.params is None else len(self.params)


@dataclass(frozen=True)
class Operator:
    """A t-norm, s-norm, aggregation or defuzzifier: spec name, code, per-format names, formula."""

    name: str
    kind: str  # "tnorm" | "snorm" | "defuzz"
    code: int
    formula: str
    formats: dict[str, tuple[str, ...]] = field(default_factory=dict)  # first name is the one written
    source: str = "fuzzylite norm.py / defuzzifier.py"


# ------------------------------------------------------------------------------------- spec checks


def _sorted(p):
    return None if all(a <= b for a, b in zip(p, p[1:])) else f"points must be sorted, got {p}"


def _tri(p):
    return _sorted(p) or (f"tri has zero width: {p}" if p[0] == p[2] else None)


def _trap(p):
    return _sorted(p) or (f"trap has zero width: {p}" if p[0] == p[3] else None)


def _positive(*idx, what="width"):
    def check(p):
        bad = [p[i] for i in idx if not p[i] > 0]
        return f"{what} must be > 0, got {bad[0]}" if bad else None
    return check


def _increasing(*pairs):
    def check(p):
        for i, j in pairs:
            if not p[i] < p[j]:
                return f"needs {p[i]} < {p[j]} (start before end)"
        return None
    return check


def _ramp(p):
    return None if p[0] != p[1] else f"ramp start and end are equal: {p}"


def _discrete(p):
    if len(p) < 2 or len(p) % 2:
        return f"discrete takes x/y pairs (an even count >= 2), got {len(p)} numbers"
    xs = p[0::2]
    return None if all(a <= b for a, b in zip(xs, xs[1:])) else f"discrete x values must be sorted, got {xs}"


# ------------------------------------------------------------------------------------ repair rules


def _rep_points(p, lo, hi):
    return R.repair_points(p, lo, hi)


def _rep_gauss2(p, lo, hi):
    return R.repair_columns(p, lo, hi, widths=(0, 2), centres=(1, 3))


def _rep_sig2(p, lo, hi):
    return R.repair_columns(p, lo, hi, slopes=(0, 2), centres=(1, 3))


def _rep_sigdiff(p, lo, hi):
    return R.repair_columns(p, lo, hi, slopes=(1, 2), centres=(0, 3))


def _rep_centre_width(p, lo, hi):
    return R.repair_columns(p, lo, hi, widths=(1,), centres=(0,))


def _rep_centres(p, lo, hi):
    return R.repair_columns(p, lo, hi, centres=tuple(range(p.shape[-1])))


def _rep_ramp(p, lo, hi):
    return R.repair_ramp(p, lo, hi)


def _rep_binary(p, lo, hi):
    return R.repair_columns(p, lo, hi, centres=(0,), slopes=(1,))


def _rep_discrete(p, lo, hi):
    return R.repair_discrete(p, lo, hi)


def _rep_none(p, lo, hi):
    return np.array(p, dtype=float, copy=True)


def _legacy(kind):
    return lambda p, lo, hi: R.repair_params(kind, p, lo, hi)


def _points_bounds(n):
    return lambda lo, hi: [(lo, hi)] * n


def _gauss_bounds(lo, hi):
    w = hi - lo
    return [(max(R.min_width(lo, hi), w / 100), w), (lo, hi)]


def _centre_width_bounds(lo, hi):
    w = hi - lo
    return [(lo, hi), (max(R.min_width(lo, hi), w / 100), w)]


# ---------------------------------------------------------------------------------------- MF table

_ID2, _ID3, _ID4 = (0, 1), (0, 1, 2), (0, 1, 2, 3)
_MATLAB_DOC = "MATLAB Fuzzy Logic Toolbox reference page"
_FL_DOC = "fuzzylite term.py (pyfuzzylite 8.0.6) / fuzzylite C++ src/term"

MF_TYPES: tuple[MFType, ...] = (
    MFType("tri", 0, ("a", "b", "c"), L.np_tri, L.nb_tri, L.ref_tri, lambda p: p[..., 1], _legacy("tri"),
           {"matlab": ("trimf", _ID3), "fll": ("Triangle", _ID3), "fcl": ("TRIAN", _ID3),
            "fml": ("triangularShape", _ID3), "thesis": ("tri", _ID3)},
           "max(min((x-a)/(b-a), (c-x)/(c-b)), 0); a vertical edge is a shoulder (1 from the edge inwards)",
           f"{_MATLAB_DOC} trimf; {_FL_DOC} Triangle", _tri, free_bounds=_points_bounds(3)),
    MFType("trap", 1, ("a", "b", "c", "d"), L.np_trap, L.nb_trap, L.ref_trap,
           lambda p: 0.5 * (p[..., 1] + p[..., 2]), _legacy("trap"),
           {"matlab": ("trapmf", _ID4), "fll": ("Trapezoid", _ID4), "fcl": ("TRAPE", _ID4),
            "fml": ("trapezoidalShape", _ID4), "thesis": ("trap", _ID4)},
           "max(min((x-a)/(b-a), 1, (d-x)/(d-c)), 0); vertical edges are shoulders",
           f"{_MATLAB_DOC} trapmf; {_FL_DOC} Trapezoid", _trap, free_bounds=_points_bounds(4)),
    MFType("gauss", 2, ("sigma", "c"), S.np_gauss, S.nb_gauss, S.ref_gauss, lambda p: p[..., 1], _legacy("gauss"),
           {"matlab": ("gaussmf", _ID2), "fll": ("Gaussian", (1, 0)), "fcl": ("GAUSS", (1, 0)),
            "fml": ("gaussianShape", (1, 0))},
           "exp(-(x-c)^2 / (2 sigma^2))", f"{_MATLAB_DOC} gaussmf; {_FL_DOC} Gaussian",
           _positive(0, what="gauss sigma"), free_bounds=_gauss_bounds),
    MFType("gbell", 3, ("a", "b", "c"), S.np_gbell, S.nb_gbell, S.ref_gbell, lambda p: p[..., 2], _legacy("gbell"),
           {"matlab": ("gbellmf", _ID3), "fll": ("Bell", (2, 0, 1)), "fcl": ("GBELL", _ID3)},
           "1 / (1 + |(x-c)/a|^(2b))", f"{_MATLAB_DOC} gbellmf; {_FL_DOC} Bell (center, width, slope)",
           _positive(0, what="gbell width a")),
    MFType("sigmoid", 4, ("a", "c"), S.np_sigmoid, S.nb_sigmoid, S.ref_sigmoid, lambda p: p[..., 1],
           _legacy("sigmoid"),
           {"matlab": ("sigmf", _ID2), "fll": ("Sigmoid", (1, 0)), "fcl": ("SIGM", _ID2)},
           "1 / (1 + exp(-a (x-c)))", f"{_MATLAB_DOC} sigmf; {_FL_DOC} Sigmoid (inflection, slope)",
           tsukamoto=(S.ts_sigmoid, S.nbts_sigmoid, S.rts_sigmoid)),
    MFType("constant", 5, ("c",), None, None, None, None, _legacy("constant"),
           {"matlab": ("constant", (0,)), "fll": ("Constant", (0,))},
           "z = c (Sugeno consequent)", f"{_MATLAB_DOC} (Sugeno output); {_FL_DOC} Constant", sugeno=True,
           free_bounds=_points_bounds(1)),
    MFType("linear", 6, None, None, None, None, None, _legacy("linear"),
           {"matlab": ("linear", ()), "fll": ("Linear", ())},
           "z = a1 x1 + ... + an xn + c (Sugeno consequent)", f"{_MATLAB_DOC} (Sugeno output); {_FL_DOC} Linear",
           sugeno=True),
    MFType("gauss2", 7, ("sigma1", "c1", "sigma2", "c2"), S.np_gauss2, S.nb_gauss2, S.ref_gauss2,
           lambda p: 0.5 * (p[..., 1] + p[..., 3]), _rep_gauss2,
           {"matlab": ("gauss2mf", _ID4), "fll": ("GaussianProduct", (1, 0, 3, 2)), "fcl": ("GAUSS2", (1, 0, 3, 2))},
           "(x < c1 ? gauss(x; sigma1, c1) : 1) * (x > c2 ? gauss(x; sigma2, c2) : 1)",
           f"{_MATLAB_DOC} gauss2mf; {_FL_DOC} GaussianProduct (meanA, sdA, meanB, sdB)",
           _positive(0, 2, what="gauss2 sigma")),
    MFType("dsigmoid", 8, ("a1", "c1", "a2", "c2"), S.np_dsigmoid, S.nb_dsigmoid, S.ref_dsigmoid,
           lambda p: 0.5 * (p[..., 1] + p[..., 3]), _rep_sig2,
           {"matlab": ("dsigmf", _ID4)},
           "sig(x; a1, c1) - sig(x; a2, c2) (signed, as MATLAB)", f"{_MATLAB_DOC} dsigmf"),
    MFType("psigmoid", 9, ("a1", "c1", "a2", "c2"), S.np_psigmoid, S.nb_psigmoid, S.ref_psigmoid,
           lambda p: 0.5 * (p[..., 1] + p[..., 3]), _rep_sig2,
           {"matlab": ("psigmf", _ID4), "fll": ("SigmoidProduct", (1, 0, 2, 3))},
           "sig(x; a1, c1) * sig(x; a2, c2)",
           f"{_MATLAB_DOC} psigmf; {_FL_DOC} SigmoidProduct (left, rising, falling, right)"),
    MFType("pishape", 10, ("a", "b", "c", "d"), S.np_pishape, S.nb_pishape, S.ref_pishape,
           lambda p: 0.5 * (p[..., 1] + p[..., 2]), _rep_points,
           {"matlab": ("pimf", _ID4), "fll": ("PiShape", _ID4)},
           "sshape(x; a, b) * zshape(x; c, d)", f"{_MATLAB_DOC} pimf; {_FL_DOC} PiShape",
           _increasing((0, 1), (2, 3)), free_bounds=_points_bounds(4)),
    MFType("sshape", 11, ("a", "b"), S.np_sshape, S.nb_sshape, S.ref_sshape, lambda p: 0.5 * (p[..., 0] + p[..., 1]),
           _rep_points, {"matlab": ("smf", _ID2), "fll": ("SShape", _ID2)},
           "0 (x <= a); 2((x-a)/(b-a))^2 (x <= (a+b)/2); 1 - 2((x-b)/(b-a))^2 (x < b); 1",
           f"{_MATLAB_DOC} smf; {_FL_DOC} SShape", _increasing((0, 1)),
           tsukamoto=(S.ts_sshape, S.nbts_sshape, S.rts_sshape), free_bounds=_points_bounds(2)),
    MFType("zshape", 12, ("a", "b"), S.np_zshape, S.nb_zshape, S.ref_zshape, lambda p: 0.5 * (p[..., 0] + p[..., 1]),
           _rep_points, {"matlab": ("zmf", _ID2), "fll": ("ZShape", _ID2)},
           "1 (x <= a); 1 - 2((x-a)/(b-a))^2 (x < (a+b)/2); 2((x-b)/(b-a))^2 (x < b); 0",
           f"{_MATLAB_DOC} zmf; {_FL_DOC} ZShape", _increasing((0, 1)),
           tsukamoto=(S.ts_zshape, S.nbts_zshape, S.rts_zshape), free_bounds=_points_bounds(2)),
    MFType("ramp", 13, ("start", "end"), L.np_ramp, L.nb_ramp, L.ref_ramp, lambda p: 0.5 * (p[..., 0] + p[..., 1]),
           _rep_ramp, {"matlab": ("linsmf", _ID2), "fll": ("Ramp", _ID2)},
           "clip((x - start) / (end - start), 0, 1): rising when start < end, falling when start > end",
           f"{_MATLAB_DOC} linsmf [a b] = ramp(a, b), linzmf [a b] = ramp(b, a); {_FL_DOC} Ramp", _ramp,
           tsukamoto=(S.ts_ramp, S.nbts_ramp, S.rts_ramp), free_bounds=_points_bounds(2)),
    MFType("concave", 14, ("inflection", "end"), S.np_concave, S.nb_concave, S.ref_concave, lambda p: p[..., 1],
           _rep_centres, {"fll": ("Concave", _ID2)},
           "i <= e, x < e: (e-i)/(2e-i-x); i >= e, x > e: (i-e)/(i-2e+x); else 1", f"{_FL_DOC} Concave",
           tsukamoto=(S.ts_concave, S.nbts_concave, S.rts_concave)),
    MFType("cosine", 15, ("center", "width"), S.np_cosine, S.nb_cosine, S.ref_cosine, lambda p: p[..., 0],
           _rep_centre_width, {"fll": ("Cosine", _ID2)},
           "|x - c| <= w/2: (1 + cos(2 pi (x-c) / w)) / 2; else 0", f"{_FL_DOC} Cosine", _positive(1),
           free_bounds=_centre_width_bounds),
    MFType("discrete", 16, None, L.np_discrete, L.nb_discrete, L.ref_discrete, None, _rep_discrete,
           {"fll": ("Discrete", ())},
           "linear interpolation between (x_i, y_i), end values held outside (numpy.interp)",
           f"{_FL_DOC} Discrete", _discrete),
    MFType("rectangle", 17, ("start", "end"), L.np_rectangle, L.nb_rectangle, L.ref_rectangle,
           lambda p: 0.5 * (p[..., 0] + p[..., 1]), _rep_centres,
           {"fll": ("Rectangle", _ID2), "fml": ("rectangularShape", _ID2)},
           "1 if min(s, e) <= x <= max(s, e) else 0", f"{_FL_DOC} Rectangle", free_bounds=_points_bounds(2)),
    MFType("spike", 18, ("center", "width"), S.np_spike, S.nb_spike, S.ref_spike, lambda p: p[..., 0],
           _rep_centre_width, {"fll": ("Spike", _ID2)}, "exp(-|10 (x - c) / w|)", f"{_FL_DOC} Spike",
           _positive(1), free_bounds=_centre_width_bounds),
    MFType("binary", 19, ("start", "direction"), L.np_binary, L.nb_binary, L.ref_binary, lambda p: p[..., 0],
           _rep_binary, {"fll": ("Binary", _ID2)},
           "1 if (direction > start and x >= start) or (direction < start and x <= start) else 0",
           f"{_FL_DOC} Binary"),
    MFType("sigdiff", 20, ("left", "rising", "falling", "right"), S.np_sigdiff, S.nb_sigdiff, S.ref_sigdiff,
           lambda p: 0.5 * (p[..., 0] + p[..., 3]), _rep_sigdiff, {"fll": ("SigmoidDifference", _ID4)},
           "|sig(x; rising, left) - sig(x; falling, right)|", f"{_FL_DOC} SigmoidDifference"),
)

def _np_formula(p, x):
    """Placeholder of a ``function`` term's membership: the evaluators fill it from its compiled formula."""
    return np.full(np.broadcast_shapes(np.shape(x), np.shape(p)[:-1]), np.nan)


MF_TYPES = MF_TYPES + (
    MFType("function", 21, (), _np_formula, None, None, None, _rep_none, {"fll": ("Function", ())},
           "the term's formula of the input variables (and x, the variable's own value, for an input term), "
           "compiled by gfstool.expr; the numpy evaluator only",
           f"{_FL_DOC} Function (fuzzylite's Function terms read the engine's variables and x)"),
)
#: types defined by a formula (``TermSpec.formula``) instead of parameters
FORMULA_SHAPES = ("function",)

BY_NAME: dict[str, MFType] = {t.name: t for t in MF_TYPES}
BY_CODE: dict[int, MFType] = {t.code: t for t in MF_TYPES}
SHAPES: tuple[str, ...] = tuple(t.name for t in MF_TYPES)
SUGENO_SHAPES: tuple[str, ...] = tuple(t.name for t in MF_TYPES if t.sugeno)
N_PARAMS: dict[str, int] = {t.name: t.n_params for t in MF_TYPES if t.n_params is not None and t.params}
MONOTONIC: tuple[str, ...] = tuple(t.name for t in MF_TYPES if t.tsukamoto is not None)
FREE_SHAPES: tuple[str, ...] = tuple(t.name for t in MF_TYPES if t.free_bounds is not None)
CODES: dict[str, int] = {t.name: t.code for t in MF_TYPES}


def check_params(kind: str, params: list[float], n_inputs: int | None = None) -> str | None:
    """Why ``params`` are not valid for an MF of ``kind`` (None when they are)."""
    t = BY_NAME[kind]
    if kind in FORMULA_SHAPES and params:
        return f"{kind} takes a formula, not parameters"
    if t.n_params is not None and len(params) != t.n_params:
        return f"{kind} takes {t.n_params} parameters, got {len(params)}"
    if kind == "linear" and n_inputs is not None and len(params) != n_inputs + 1:
        return f"linear takes n_inputs + 1 = {n_inputs + 1} parameters, got {len(params)}"
    return t.check(list(params)) if t.check else None


def width(kind: str, params: list[float]) -> int:
    """Parameter slots this term needs in the compiled arrays."""
    return len(params)


# -------------------------------------------------------------------------------- format name maps


def to_format(fmt: str, kind: str, params: list[float]) -> tuple[str, list[float]] | None:
    """(format's MF name, parameters in the format's order), or None if the format has no such MF.
    ``ramp`` writes MATLAB ``linzmf [end start]`` when it falls."""
    t = BY_NAME[kind]
    if fmt == "octave":
        fmt = "matlab"
    if fmt not in t.formats:
        return None
    name, order = t.formats[fmt]
    if kind == "ramp" and fmt == "matlab" and params[0] > params[1]:
        return "linzmf", [params[1], params[0]]
    if not order:
        return name, list(params)
    return name, [params[i] for i in order]


def from_format(fmt: str, name: str, params: list[float]) -> tuple[str, list[float]] | None:
    """(spec MF type, spec-ordered parameters) of a format's MF ``name``, or None if unknown. Names
    compare case-insensitively for FCL (its keywords are upper case)."""
    if fmt == "octave":
        fmt = "matlab"
    if fmt == "matlab" and name == "linzmf":
        return "ramp", [params[1], params[0]] if len(params) == 2 else list(params)
    key = name.upper() if fmt == "fcl" else name
    for t in MF_TYPES:
        got = t.formats.get(fmt)
        if got is None or (got[0].upper() if fmt == "fcl" else got[0]) != key:
            continue
        order = got[1]
        if not order or len(params) != len(order):
            return t.name, list(params)
        out = [0.0] * len(order)
        for k, i in enumerate(order):
            out[i] = params[k]
        return t.name, out
    return None


def format_mf_names(fmt: str) -> dict[str, str]:
    """{spec type: format name} of every MF the format names."""
    out = {}
    for t in MF_TYPES:
        got = t.formats.get("matlab" if fmt == "octave" else fmt)
        if got is not None:
            out[t.name] = got[0]
    return out


# ---------------------------------------------------------------------------------------- operators


def _op(name, kind, code, formula, **formats):
    return Operator(name, kind, code, formula, {k: tuple(v) if isinstance(v, (list, tuple)) else (v,)
                                                for k, v in formats.items() if v})


TNORMS: tuple[Operator, ...] = (
    _op("min", "tnorm", N.T_MIN, "min(a, b)", matlab="min", fll="Minimum", fcl="MIN", fml="MIN"),
    _op("prod", "tnorm", N.T_PROD, "a b", matlab="prod", octave=("prod", "algebraic_product"),
        fll="AlgebraicProduct", fcl="PROD", fml="PROD"),
    _op("bounded_difference", "tnorm", N.T_BOUNDED, "max(0, a + b - 1)", octave="bounded_difference",
        fll="BoundedDifference", fcl="BDIF", fml="BDIF"),
    _op("drastic", "tnorm", N.T_DRASTIC, "min(a, b) if max(a, b) = 1 else 0", octave="drastic_product",
        fll="DrasticProduct", fcl=("DPROD", "DMIN"), fml="DRP"),
    _op("einstein", "tnorm", N.T_EINSTEIN, "ab / (2 - (a + b - ab))", octave="einstein_product",
        fll="EinsteinProduct", fcl="EPROD", fml="EPROD"),
    _op("hamacher", "tnorm", N.T_HAMACHER, "ab / (a + b - ab) (0 if a + b = 0)", octave="hamacher_product",
        fll="HamacherProduct", fcl="HPROD", fml="HPROD"),
    _op("nilpotent_min", "tnorm", N.T_NILPOTENT, "min(a, b) if a + b > 1 else 0", fll="NilpotentMinimum",
        fcl=("NMIN", "NIPMIN"), fml="NILMIN"),
)

SNORMS: tuple[Operator, ...] = (
    _op("max", "snorm", N.S_MAX, "max(a, b)", matlab="max", fll="Maximum", fcl="MAX", fml="MAX"),
    _op("probor", "snorm", N.S_PROBOR, "a + b - ab", matlab="probor", octave=("probor", "algebraic_sum"),
        fll="AlgebraicSum", fcl=("ASUM", "PROBOR"), fml="PROBOR"),
    _op("bounded_sum", "snorm", N.S_BOUNDED, "min(1, a + b)", octave="bounded_sum", fll="BoundedSum",
        fcl="BSUM", fml="BSUM"),
    _op("drastic_sum", "snorm", N.S_DRASTIC, "max(a, b) if min(a, b) = 0 else 1", octave="drastic_sum",
        fll="DrasticSum", fcl=("DSUM", "DMAX"), fml="DRS"),
    _op("einstein_sum", "snorm", N.S_EINSTEIN, "(a + b) / (1 + ab)", octave="einstein_sum", fll="EinsteinSum",
        fcl=("ESUM", "EINSTEIN"), fml="ESUM"),
    _op("hamacher_sum", "snorm", N.S_HAMACHER, "(a + b - 2ab) / (1 - ab) (1 if ab = 1)", octave="hamacher_sum",
        fll="HamacherSum", fcl=("HSUM", "HAMACHER"), fml="HSUM"),
    _op("nilpotent_max", "snorm", N.S_NILPOTENT, "max(a, b) if a + b < 1 else 1", fll="NilpotentMaximum",
        fcl=("NMAX", "NIPMAX"), fml="NILMAX"),
    _op("normalized_sum", "snorm", N.S_NORMALIZED, "(a + b) / max(1, a + b)", fll="NormalizedSum", fcl="NSUM"),
    _op("sum", "snorm", N.S_SUM, "a + b (unbounded; MATLAB's sum aggregation)", matlab="sum",
        fll="UnboundedSum", fcl="SUM", fml="SUM"),
)

DEFUZZIFIERS: tuple[Operator, ...] = (
    _op("centroid", "defuzz", 0, "sum(y g(y)) / sum(g(y)) on the grid (or exact, exact_centroid)",
        matlab="centroid", fll="Centroid", fcl="COG", fml="COG"),
    _op("bisector", "defuzz", 1, "first grid point where the running sum reaches half the total",
        matlab="bisector", fll="Bisector", fcl=("COA", "BIS"), fml="COA"),
    _op("mom", "defuzz", 2, "mean of the grid points at the maximum", matlab="mom", fll="MeanOfMaximum",
        fcl=("MOM", "MM"), fml="MOM"),
    _op("som", "defuzz", 3, "smallest grid point at the maximum", matlab="som", fll="SmallestOfMaximum",
        fcl=("LM", "SOM"), fml="LM"),
    _op("lom", "defuzz", 4, "largest grid point at the maximum", matlab="lom", fll="LargestOfMaximum",
        fcl=("RM", "LOM"), fml="RM"),
    _op("wtaver", "defuzz", 5, "sum(w z) / sum(w): Sugeno z, Mamdani MF centres, Tsukamoto inverse MF(w)",
        matlab="wtaver", fll="WeightedAverage", fcl="COGS", fml="WA"),
    _op("wtsum", "defuzz", 6, "sum(w z)", matlab="wtsum", fll="WeightedSum", fcl="COGSS"),
)

#: aggregation: the s-norms, under the codes compiled.agg_op always had (0 max, 1 sum, 2 probor) first
AGGREGATIONS: tuple[str, ...] = ("max", "sum", "probor", "bounded_sum", "drastic_sum", "einstein_sum",
                                 "hamacher_sum", "nilpotent_max", "normalized_sum")
TNORM_NAMES: tuple[str, ...] = tuple(o.name for o in TNORMS)
SNORM_NAMES: tuple[str, ...] = tuple(o.name for o in SNORMS)
DEFUZZ_NAMES: tuple[str, ...] = tuple(o.name for o in DEFUZZIFIERS)
TNORM_CODE = {o.name: o.code for o in TNORMS}
SNORM_CODE = {o.name: o.code for o in SNORMS}
AGG_CODE = {n: i for i, n in enumerate(AGGREGATIONS)}
#: aggregation code -> s-norm code
AGG_SNORM = np.array([SNORM_CODE[n] for n in AGGREGATIONS], dtype=np.int64)
DEFUZZ_CODE = {o.name: o.code for o in DEFUZZIFIERS}


def operator_names(fmt: str, kind: str) -> dict[str, str]:
    """{spec name: the format's name written} for t-norms, s-norms or defuzzifiers (kind)."""
    table = {"tnorm": TNORMS, "snorm": SNORMS, "defuzz": DEFUZZIFIERS}[kind]
    out = {}
    for o in table:
        names = o.formats.get(fmt) or (o.formats.get("matlab") if fmt == "octave" else None)
        if names:
            out[o.name] = names[0]
    return out


def operator_from(fmt: str, kind: str, name: str) -> str | None:
    """The spec name of a format's operator ``name`` (every alias), or None."""
    table = {"tnorm": TNORMS, "snorm": SNORMS, "defuzz": DEFUZZIFIERS}[kind]
    key = name.upper() if fmt in ("fcl", "fml") else name
    fmts = (fmt, "matlab") if fmt == "octave" else (fmt,)
    for o in table:
        for f in fmts:
            for n in o.formats.get(f, ()):
                if (n.upper() if fmt in ("fcl", "fml") else n) == key:
                    return o.name
    return None


__all__ = ["AGGREGATIONS", "AGG_SNORM", "BY_CODE", "BY_NAME", "CODES", "DEFUZZIFIERS", "FREE_SHAPES", "MF_TYPES",
           "MFType", "MONOTONIC", "N_PARAMS", "Operator", "SHAPES", "SNORMS", "SUGENO_SHAPES", "TNORMS",
           "check_params", "format_mf_names", "from_format", "operator_from", "operator_names", "to_format"]
_ = math
