"""Safe arithmetic expressions: parsed with ``ast`` against a whitelist, never ``eval``-ed.

The language (everything else is a SpecError naming the text and the column)::

    numbers (int or float literals), names given by the caller, pi
    + - * / **  unary - and +  parentheses
    comparisons < <= > >= == != (chains allowed: a < b < c)
    where(c, a, b)                      a where c is true (nonzero), else b
    abs(x) sqrt(x) exp(x) log(x) sin(x) cos(x) tan(x) tanh(x) sign(x)
    min(a, b, ...) max(a, b, ...) atan2(y, x) clip(x, lo, hi)

``compile_expr(text, names)`` returns an ``Expr``: call it with ``{name: array}`` to evaluate it over
broadcast float arrays (numpy semantics: sqrt(-1) is nan, 1/0 is inf, no exception).
``to_python_source(text, names)`` emits Python source for the same expression, regenerated from the
validated tree (never the user's text), for code generation such as a numba ``njit`` right-hand side.
"""

from __future__ import annotations

import ast
import math
from dataclasses import dataclass, field
from typing import Callable, Iterable, Literal, Mapping

import numpy as np

from gfstool.errors import SpecError

#: function name -> (min args, max args or None for variadic)
FUNCTIONS: dict[str, tuple[int, int | None]] = {
    "abs": (1, 1), "sqrt": (1, 1), "exp": (1, 1), "log": (1, 1), "sin": (1, 1), "cos": (1, 1),
    "tan": (1, 1), "tanh": (1, 1), "sign": (1, 1), "min": (2, None), "max": (2, None),
    "atan2": (2, 2), "clip": (3, 3), "where": (3, 3),
}
#: named constants (a caller's name of the same spelling shadows them)
CONSTANTS: dict[str, float] = {"pi": math.pi}
MAX_LENGTH = 2000
MAX_DEPTH = 60

_BINOPS = {ast.Add: "+", ast.Sub: "-", ast.Mult: "*", ast.Div: "/", ast.Pow: "**"}
_CMPOPS = {ast.Lt: "<", ast.LtE: "<=", ast.Gt: ">", ast.GtE: ">=", ast.Eq: "==", ast.NotEq: "!="}
_UNOPS = {ast.USub: "-", ast.UAdd: "+"}

_NP_FUNCS: dict[str, Callable[..., np.ndarray]] = {
    "abs": np.abs, "sqrt": np.sqrt, "exp": np.exp, "log": np.log, "sin": np.sin, "cos": np.cos,
    "tan": np.tan, "tanh": np.tanh, "sign": np.sign, "atan2": np.arctan2,
}
_NP_BIN = {"+": np.add, "-": np.subtract, "*": np.multiply, "/": np.true_divide, "**": np.power}
_NP_CMP = {"<": np.less, "<=": np.less_equal, ">": np.greater, ">=": np.greater_equal,
           "==": np.equal, "!=": np.not_equal}


def _column(text: str, node: ast.AST) -> int:
    """1-based character column of ``node`` in ``text`` (ast offsets are UTF-8 bytes per line)."""
    lines = text.split("\n")
    line_no = getattr(node, "lineno", 1)
    line = lines[line_no - 1] if line_no - 1 < len(lines) else ""
    col = len(line.encode("utf-8")[: node.col_offset].decode("utf-8", errors="ignore")) + 1
    return col + sum(len(s) + 1 for s in lines[: line_no - 1])


def _error(text: str, col: int | None, msg: str) -> SpecError:
    """SpecError 'expression 'text', column N: msg' with a caret under the column."""
    if col is None:
        return SpecError(f"expression {text!r}: {msg}")
    out = f"expression {text!r}, column {col}: {msg}"
    if "\n" not in text and len(text) <= 120:
        out += f"\n    {text}\n    {' ' * (col - 1)}^"
    return SpecError(out)


def _parse(text: str) -> ast.Expression:
    if not isinstance(text, str):
        raise SpecError(f"expression must be a string, got {type(text).__name__}")
    if not text.strip():
        raise SpecError("expression is empty")
    if len(text) > MAX_LENGTH:
        raise SpecError(f"expression is longer than {MAX_LENGTH} characters")
    text = text.strip()
    try:
        tree = ast.parse(text, mode="eval")
    except SyntaxError as exc:
        if exc.offset is None or exc.lineno is None:
            raise _error(text, None, f"syntax error: {exc.msg}") from None
        if exc.offset == 0:  # CPython reports the end of the input as offset 0
            raise _error(text, len(text) + 1, "syntax error: unexpected end of expression") from None
        lines = text.split("\n")
        col = exc.offset + sum(len(s) + 1 for s in lines[: exc.lineno - 1])
        raise _error(text, min(col, len(text) + 1), f"syntax error: {exc.msg}") from None
    except (ValueError, RecursionError, MemoryError) as exc:
        raise SpecError(f"cannot parse expression {text!r}: {type(exc).__name__}") from None
    return tree


def _validate(text: str, tree: ast.Expression, names: frozenset[str]) -> list[str]:
    """Check every node against the whitelist. Returns the names used, in order of first use."""
    used: list[str] = []

    def fail(node: ast.AST, msg: str) -> SpecError:
        return _error(text, _column(text, node), msg)

    def visit(node: ast.AST, depth: int) -> None:
        if depth > MAX_DEPTH:
            raise fail(node, f"expression nested deeper than {MAX_DEPTH} levels")
        if isinstance(node, ast.Constant):
            v = node.value
            if isinstance(v, bool) or not isinstance(v, (int, float)):
                raise fail(node, f"only numbers are allowed as literals, got {v!r}")
            try:
                f = float(v)
            except OverflowError:
                raise fail(node, "number too large") from None
            if not math.isfinite(f):
                raise fail(node, "number too large")
        elif isinstance(node, ast.Name):
            if not isinstance(node.ctx, ast.Load):  # pragma: no cover - eval mode only loads
                raise fail(node, "assignment is not allowed")
            if node.id in names:
                if node.id not in used:
                    used.append(node.id)
            elif node.id in FUNCTIONS:
                raise fail(node, f"function {node.id!r} must be called, e.g. {node.id}(x)")
            elif node.id not in CONSTANTS:
                known = sorted(names) + sorted(CONSTANTS)
                raise fail(node, f"unknown name {node.id!r} (known names: {', '.join(known)})")
        elif isinstance(node, ast.BinOp):
            if type(node.op) not in _BINOPS:
                raise fail(node, f"operator {type(node.op).__name__} is not allowed (use + - * / **)")
            visit(node.left, depth + 1)
            visit(node.right, depth + 1)
        elif isinstance(node, ast.UnaryOp):
            if type(node.op) not in _UNOPS:
                raise fail(node, f"unary operator {type(node.op).__name__} is not allowed")
            visit(node.operand, depth + 1)
        elif isinstance(node, ast.Compare):
            for op in node.ops:
                if type(op) not in _CMPOPS:
                    raise fail(node, f"comparison {type(op).__name__} is not allowed (use < <= > >= == !=)")
            visit(node.left, depth + 1)
            for c in node.comparators:
                visit(c, depth + 1)
        elif isinstance(node, ast.Call):
            if not isinstance(node.func, ast.Name) or node.func.id not in FUNCTIONS:
                what = node.func.id if isinstance(node.func, ast.Name) else "this"
                raise fail(node, f"calling {what!r} is not allowed; functions are {', '.join(FUNCTIONS)}")
            if node.keywords:
                raise fail(node, f"{node.func.id}() takes no keyword arguments")
            if any(isinstance(a, ast.Starred) for a in node.args):
                raise fail(node, f"{node.func.id}() takes no *arguments")
            lo, hi = FUNCTIONS[node.func.id]
            n = len(node.args)
            if n < lo or (hi is not None and n > hi):
                want = f"{lo}" if lo == hi else (f"at least {lo}" if hi is None else f"{lo} to {hi}")
                raise fail(node, f"{node.func.id}() takes {want} argument(s), got {n}")
            for a in node.args:
                visit(a, depth + 1)
        else:
            raise fail(node, f"{type(node).__name__} is not allowed in an expression")

    visit(tree.body, 0)
    return used


# ----------------------------------------------------------------------------------------- evaluation

Env = Mapping[str, np.ndarray]
_Fn = Callable[[Env], np.ndarray]


def _build(node: ast.AST) -> _Fn:
    """A closure tree evaluating a validated node with numpy."""
    if isinstance(node, ast.Constant):
        value = np.float64(node.value)
        return lambda env: value
    if isinstance(node, ast.Name):
        name = node.id
        const = CONSTANTS.get(name)
        if const is not None:
            c = np.float64(const)
            return lambda env: env[name] if name in env else c
        return lambda env: env[name]
    if isinstance(node, ast.BinOp):
        f, l, r = _NP_BIN[_BINOPS[type(node.op)]], _build(node.left), _build(node.right)
        return lambda env: f(l(env), r(env))
    if isinstance(node, ast.UnaryOp):
        o = _build(node.operand)
        if isinstance(node.op, ast.USub):
            return lambda env: np.negative(o(env))
        return o
    if isinstance(node, ast.Compare):
        parts = [_build(node.left)] + [_build(c) for c in node.comparators]
        ops = [_NP_CMP[_CMPOPS[type(op)]] for op in node.ops]

        def compare(env: Env) -> np.ndarray:
            vals = [p(env) for p in parts]
            out = ops[0](vals[0], vals[1])
            for k in range(1, len(ops)):
                out = np.logical_and(out, ops[k](vals[k], vals[k + 1]))
            return out.astype(float)

        return compare
    assert isinstance(node, ast.Call)  # guaranteed by _validate
    name = node.func.id  # type: ignore[attr-defined]
    args = [_build(a) for a in node.args]
    if name in _NP_FUNCS:
        f1 = _NP_FUNCS[name]
        return lambda env: f1(*[a(env) for a in args])
    if name == "min":
        return lambda env: _reduce(_min, [a(env) for a in args])
    if name == "max":
        return lambda env: _reduce(_max, [a(env) for a in args])
    if name == "clip":
        x, lo, hi = args
        return lambda env: _min(_max(x(env), lo(env)), hi(env))
    c, a, b = args  # where
    return lambda env: np.where(np.asarray(c(env)) != 0, a(env), b(env))


def _min(a, b):
    """Python's min(a, b): a unless b < a (ties and nan as in Python, unlike np.minimum)."""
    return np.where(np.less(b, a), b, a)


def _max(a, b):
    """Python's max(a, b): a unless b > a."""
    return np.where(np.greater(b, a), b, a)


def _reduce(f, vals: list) -> np.ndarray:
    out = vals[0]
    for v in vals[1:]:
        out = f(out, v)
    return out


@dataclass(frozen=True, eq=False)
class Expr:
    """A validated expression. ``expr(env)`` evaluates it with numpy over broadcast float arrays.

    text: the source; names: the names it may use; names_used: those it does use (first-use order);
    is_constant: no name is used (``expr({})`` gives a 0-d array).
    """

    text: str
    names: frozenset[str]
    names_used: tuple[str, ...]
    tree: ast.Expression = field(repr=False)
    _fn: _Fn = field(repr=False)

    @property
    def is_constant(self) -> bool:
        return not self.names_used

    def __call__(self, env: Env) -> np.ndarray:
        """Value of the expression; ``env`` maps (at least) ``names_used`` to arrays that broadcast."""
        missing = [n for n in self.names_used if n not in env]
        if missing:
            raise SpecError(f"expression {self.text!r}: no value for {', '.join(missing)}")
        fenv = {n: np.asarray(env[n], dtype=float) for n in self.names_used}
        with np.errstate(all="ignore"):
            return np.asarray(self._fn(fenv), dtype=float)

    def to_python_source(self, mode: Literal["scalar", "array"] = "scalar",
                         rename: Mapping[str, str] | None = None) -> str:
        """See ``to_python_source``."""
        return _Emitter(mode, dict(rename or {})).emit(self.tree.body)


def compile_expr(text: str, names: Iterable[str]) -> Expr:
    """Parse and validate ``text`` using only ``names`` (plus ``pi``). SpecError on anything else."""
    allowed = frozenset(names)
    tree = _parse(text)
    used = _validate(text.strip(), tree, allowed)
    return Expr(text.strip(), allowed, tuple(used), tree, _build(tree.body))


# ----------------------------------------------------------------------------------- code generation

_MATH = {"sqrt": "math.sqrt", "exp": "math.exp", "log": "math.log", "sin": "math.sin", "cos": "math.cos",
         "tan": "math.tan", "tanh": "math.tanh", "atan2": "math.atan2", "abs": "abs", "sign": "np.sign"}
_NP = {"sqrt": "np.sqrt", "exp": "np.exp", "log": "np.log", "sin": "np.sin", "cos": "np.cos",
       "tan": "np.tan", "tanh": "np.tanh", "atan2": "np.arctan2", "abs": "np.abs", "sign": "np.sign"}


class _Emitter:
    """Python source from a validated tree. Every sub-expression is parenthesised, so precedence is
    that of the tree; numbers are emitted as float literals (no integer arithmetic, no big ints)."""

    def __init__(self, mode: str, rename: dict[str, str]):
        if mode not in ("scalar", "array"):
            raise ValueError(f"mode must be 'scalar' or 'array', got {mode!r}")
        self.array = mode == "array"
        self.rename = rename

    def _number(self, v: float) -> str:
        # array mode: numpy scalars, so that constant sub-expressions follow numpy too (1.0 / 0.0 is inf)
        return f"np.float64({v!r})" if self.array else repr(v)

    @staticmethod
    def _minmax(name: str, a: str, b: str) -> str:
        """Python's min/max semantics (a unless b is smaller/larger) with numpy: np.where, not np.minimum."""
        op = "<" if name == "min" else ">"
        return f"np.where(({b}) {op} ({a}), {b}, {a})"

    def emit(self, node: ast.AST) -> str:
        if isinstance(node, ast.Constant):
            return self._number(float(node.value))
        if isinstance(node, ast.Name):
            if node.id in self.rename:
                return f"({self.rename[node.id]})"
            if node.id in CONSTANTS:
                return self._number(CONSTANTS[node.id])
            return node.id
        if isinstance(node, ast.BinOp):
            return f"({self.emit(node.left)} {_BINOPS[type(node.op)]} {self.emit(node.right)})"
        if isinstance(node, ast.UnaryOp):
            return f"({_UNOPS[type(node.op)]}{self.emit(node.operand)})"
        if isinstance(node, ast.Compare):
            vals = [self.emit(node.left)] + [self.emit(c) for c in node.comparators]
            cmps = [f"({vals[k]} {_CMPOPS[type(op)]} {vals[k + 1]})" for k, op in enumerate(node.ops)]
            # comparisons are floats 0/1, as in Expr (numpy would make a bool, and ufuncs of bools
            # give float16 or fail)
            if self.array:
                out = cmps[0]
                for c in cmps[1:]:
                    out = f"np.logical_and({out}, {c})"
                return f"np.asarray({out}, dtype=np.float64)"
            return f"float({' and '.join(cmps)})"
        assert isinstance(node, ast.Call)  # guaranteed by _validate
        name = node.func.id  # type: ignore[attr-defined]
        args = [self.emit(a) for a in node.args]
        if name in _MATH:
            fn = (_NP if self.array else _MATH)[name]
            return f"{fn}({', '.join(args)})"
        if name in ("min", "max"):
            if not self.array:
                return f"{name}({', '.join(args)})"
            out = args[0]
            for a in args[1:]:
                out = self._minmax(name, out, a)
            return out
        if name == "clip":
            x, lo, hi = args
            if self.array:
                return self._minmax("min", self._minmax("max", x, lo), hi)
            return f"min(max({x}, {lo}), {hi})"
        c, a, b = args  # where
        if self.array:
            return f"np.where({c} != 0, {a}, {b})"
        return f"({a} if {c} else {b})"


def to_python_source(text: str, names: Iterable[str], *, mode: Literal["scalar", "array"] = "scalar",
                     rename: Mapping[str, str] | None = None) -> str:
    """Validate ``text`` and emit an equivalent Python expression as source.

    ``mode="scalar"`` uses ``math`` functions, builtin ``min``/``max``/``float`` and ``a if c else b``
    (good for a numba ``njit`` of floats); ``mode="array"`` uses ``np`` ufuncs and ``np.where`` (min and
    max keep Python's tie and nan rules: ``min(a, b)`` is a unless b < a); pass float values. Comparisons give 0.0 / 1.0 in both modes.
    Scalar mode follows Python (or numba) float semantics: plain Python raises on sqrt(-1) or 1/0 and
    gives a complex for (-8) ** (1/3); numba's default error model raises ZeroDivisionError on 1/0.
    The emitted code needs ``math`` and ``np`` (numpy) in its globals. ``rename`` maps a name to the
    source that replaces it (e.g. ``{"x2": "x[1]"}``); it is the caller's code, inserted in parentheses.
    Numbers are emitted as floats (``np.float64`` in array mode), so the result is float arithmetic as
    with ``Expr.__call__``.
    """
    expr = compile_expr(text, names)
    if rename:
        unknown = set(rename) - expr.names
        if unknown:
            raise SpecError(f"rename names {sorted(unknown)} are not among the expression's names")
    return expr.to_python_source(mode, rename)


__all__ = ["CONSTANTS", "FUNCTIONS", "Expr", "compile_expr", "to_python_source"]
