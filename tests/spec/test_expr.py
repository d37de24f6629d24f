"""Safe expression compiler: whitelist, error positions, numpy values equal Python math, code generation."""

from __future__ import annotations

import math
import sys

import numpy as np
import pytest
from hypothesis import example, HealthCheck, assume, given, settings
from hypothesis import strategies as st

from gfstool.errors import SpecError
from gfstool.expr import compile_expr, to_python_source

NAMES = ("x", "y", "z")

# ------------------------------------------------------------------------------- a reference tree
# Expressions are generated as trees, rendered to text and evaluated independently with Python math.

UNARY = {
    "abs": abs, "sqrt": math.sqrt, "exp": math.exp, "log": math.log, "sin": math.sin, "cos": math.cos,
    "tan": math.tan, "tanh": math.tanh, "sign": lambda v: float((v > 0) - (v < 0)),
}
BINARY = {"+": lambda a, b: a + b, "-": lambda a, b: a - b, "*": lambda a, b: a * b,
          "/": lambda a, b: a / b, "**": lambda a, b: math.pow(a, b)}  # real power: a negative base to a
# fractional exponent is a domain error (numpy: nan), not Python's complex result
CMP = {"<": lambda a, b: a < b, "<=": lambda a, b: a <= b, ">": lambda a, b: a > b,
       ">=": lambda a, b: a >= b, "==": lambda a, b: a == b, "!=": lambda a, b: a != b}


def leaf():
    return st.one_of(
        st.sampled_from(NAMES).map(lambda n: (n, lambda env, n=n: env[n])),
        # a negative literal is parenthesised: "-2.0 ** x" would read as -(2.0 ** x)
        st.floats(-5, 5, allow_nan=False).map(
            lambda v: (repr(v) if math.copysign(1.0, v) > 0 else f"({v!r})", lambda env, v=v: v)),
        st.integers(0, 4).map(lambda v: (str(v), lambda env, v=v: float(v))),
        st.just(("pi", lambda env: math.pi)),
    )


def extend(children):
    def unary(f, c):
        return (f"{f}({c[0]})", lambda env: UNARY[f](c[1](env)))

    def binary(op, a, b):
        return (f"({a[0]} {op} {b[0]})", lambda env: BINARY[op](a[1](env), b[1](env)))

    def neg(a):
        return (f"(-{a[0]})", lambda env: -a[1](env))

    def cmp(op, a, b):
        return (f"({a[0]} {op} {b[0]})", lambda env: float(CMP[op](a[1](env), b[1](env))))

    def where(c, a, b):
        return (f"where({c[0]}, {a[0]}, {b[0]})", lambda env: a[1](env) if c[1](env) != 0 else b[1](env))

    def minmax(f, args):
        fn = min if f == "min" else max
        return (f"{f}({', '.join(a[0] for a in args)})", lambda env: fn(a[1](env) for a in args))

    def clip(a, lo, hi):
        return (f"clip({a[0]}, {lo[0]}, {hi[0]})", lambda env: min(max(a[1](env), lo[1](env)), hi[1](env)))

    def atan2(a, b):
        return (f"atan2({a[0]}, {b[0]})", lambda env: math.atan2(a[1](env), b[1](env)))

    return st.one_of(
        st.builds(unary, st.sampled_from(sorted(UNARY)), children),
        st.builds(binary, st.sampled_from(sorted(BINARY)), children, children),
        st.builds(neg, children),
        st.builds(cmp, st.sampled_from(sorted(CMP)), children, children),
        st.builds(where, children, children, children),
        st.builds(minmax, st.sampled_from(["min", "max"]), st.lists(children, min_size=2, max_size=3)),
        st.builds(clip, children, children, children),
        st.builds(atan2, children, children),
    )


exprs = st.recursive(leaf(), extend, max_leaves=8)
values = st.floats(-3, 3, allow_nan=False)


def reference(fn, env) -> float:
    """Python math value, nan where math raises a domain/overflow error (numpy's nan/inf cases)."""
    try:
        v = fn(env)
    except (ValueError, ZeroDivisionError, OverflowError, TypeError):
        return math.nan
    if isinstance(v, complex):
        return math.nan
    return float(v)


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(exprs, st.lists(st.tuples(values, values, values), min_size=1, max_size=6))
def test_vectorized_values_equal_python_math(tree, points):
    text, fn = tree
    e = compile_expr(text, NAMES)
    arr = np.array(points)
    env = {"x": arr[:, 0], "y": arr[:, 1], "z": arr[:, 2]}
    got = np.broadcast_to(e(env), (len(points),))
    for k, (xv, yv, zv) in enumerate(points):
        want = reference(fn, {"x": xv, "y": yv, "z": zv})
        if math.isfinite(want) and abs(want) < 1e6:  # far from poles, where 1-ulp differences explode
            assert got[k] == pytest.approx(want, rel=1e-6, abs=1e-9), (text, xv, yv, zv)


def test_values_and_broadcasting():
    e = compile_expr("center - iTrap1 * 2", ["center", "iTrap1"])
    assert e.names_used == ("center", "iTrap1")
    out = e({"center": np.array([50.0, 51.0]), "iTrap1": np.array([[0.5], [1.0], [2.0]])})
    np.testing.assert_allclose(out, [[49, 50], [48, 49], [46, 47]])
    assert compile_expr("2 ** -1", []).__call__({}) == 0.5  # integers are floats: no int power error
    assert compile_expr("1 / 0", [])({}) == np.inf  # numpy semantics, no exception
    assert np.isnan(compile_expr("sqrt(0 - 1)", [])({}))
    c = compile_expr("0 < x <= 2", ["x"])
    np.testing.assert_array_equal(c({"x": np.array([0.0, 1.0, 2.0, 3.0])}), [0, 1, 1, 0])
    assert compile_expr("3", ["x"]).is_constant
    assert compile_expr("  x + 1  ", ["x", "unused"]).names_used == ("x",)


def test_missing_value_is_an_error():
    e = compile_expr("x + y", ["x", "y"])
    with pytest.raises(SpecError, match="no value for y"):
        e({"x": 1.0})


# ----------------------------------------------------------------------------------------- safety

ATTACKS = [
    "__import__('os').system('echo hi')", "().__class__.__bases__[0].__subclasses__()", "x.real",
    "open('/etc/passwd')", "eval('1')", "exec('1')", "lambda: 1", "[x for x in (1, 2)]", "x[0]", "(x := 1)",
    "f'{x}'", "'abc'", "b'abc'", "True", "None", "1j", "sin(x=1)", "max(*x)", "x if x else 1", "x and 1",
    "not x", "~x", "x % 2", "x // 2", "x @ x", "x << 1", "x is x", "x in x", "{1: 2}", "{1}", "(1, 2)",
    "globals()", "getattr(x, 'y')", "sin.__call__(1)", "sin", "x = 1", "import os", "yield x", "await x",
    "...", "1e999", "sin(1)(2)", "abs(1, 2)", "clip(1, 2)", "where(1, 2)", "min(1)",
]


@pytest.mark.parametrize("text", ATTACKS)
def test_forbidden_constructs_are_spec_errors(text):
    with pytest.raises(SpecError) as info:
        compile_expr(text, ["x"])
    assert repr(text.strip()) in str(info.value)


def test_error_positions_and_messages():
    with pytest.raises(SpecError, match=r"column 5: unknown name 'cener'") as info:
        compile_expr("1 + cener - iTrap1", ["center", "iTrap1"])
    assert "known names: center, iTrap1, pi" in str(info.value)
    assert "\n    1 + cener - iTrap1\n        ^" in str(info.value)
    with pytest.raises(SpecError, match=r"column 4: syntax error"):
        compile_expr("1 +* 2", [])
    with pytest.raises(SpecError, match=r"column 4: syntax error: unexpected end"):
        compile_expr("a +", ["a"])
    with pytest.raises(SpecError, match=r"column 5: calling 'foo' is not allowed"):
        compile_expr("1 + foo(2)", [])
    with pytest.raises(SpecError, match="empty"):
        compile_expr("   ", [])
    with pytest.raises(SpecError, match="longer than"):
        compile_expr("1+" * 2000 + "1", [])
    with pytest.raises(SpecError, match="deeper"):
        compile_expr("-" * 200 + "1", [])
    with pytest.raises(SpecError, match="must be a string"):
        compile_expr(3, [])  # type: ignore[arg-type]


_EVENTS: list[str] = []
_WATCH = False
_BAD_PREFIXES = ("exec", "import", "open", "os.", "subprocess.", "shutil.", "socket.", "ctypes.",
                 "builtins.input", "object.__getattr__", "object.__setattr__", "code.__new__")


def _hook(event: str, args) -> None:
    if _WATCH and event.startswith(_BAD_PREFIXES):
        _EVENTS.append(event)


sys.addaudithook(_hook)  # cannot be removed; inert unless _WATCH is set

TOKENS = ["x", "y", "1", "2.5", "(", ")", ",", "+", "-", "*", "/", "**", "<", "==", ".", "[", "]", ":", "=",
          "lambda", "__import__", "'os'", "os", "system", "__class__", "open", "eval", "sin", "where",
          "clip", "if", "else", "for", "in", "not", "and", "@", "%", "{", "}", "\\", "'", '"', " ", "\n",
          "print", "exec", "globals", "__builtins__"]


def _try(text: str) -> None:
    global _WATCH
    _WATCH = True
    try:
        try:
            e = compile_expr(text, ["x", "y"])
        except SpecError:
            return
        out = e({"x": np.arange(3.0), "y": np.float64(2.0)})
        assert isinstance(out, np.ndarray) and out.dtype == float
    finally:
        _WATCH = False
    assert not _EVENTS, (text, _EVENTS)


@settings(max_examples=400, deadline=None)
@given(st.text(max_size=60))
def test_random_text_never_executes(text):
    _try(text)


@settings(max_examples=600, deadline=None)
@given(st.lists(st.sampled_from(TOKENS), max_size=14).map("".join))
def test_random_token_soup_never_executes(text):
    _try(text)


def test_audit_hook_sees_execution():
    """The safety tests can fail: the hook does record code execution and imports."""
    global _WATCH
    _WATCH = True
    try:
        exec("1")  # noqa: S102 - the test's own literal
    finally:
        _WATCH = False
    assert _EVENTS == ["exec"]
    _EVENTS.clear()


# -------------------------------------------------------------------------------- code generation


@settings(max_examples=150, deadline=None)
@given(exprs, values, values, values)
@example(("((-1.0) ** pi)", None), 0.0, 0.0, 0.0)  # found: Python's float power of literals is complex here
@example(("(x != atan2(x, ((-1.0) ** 1.5)))", None), 0.0, 0.0, 0.0)  # found: ... and math.atan2 refuses it
def test_generated_source_equals_expr(tree, xv, yv, zv):
    text, _ = tree
    e = compile_expr(text, NAMES)
    want = float(e({"x": xv, "y": yv, "z": zv}))
    assume(math.isfinite(want) and abs(want) < 1e6)
    arr_src = to_python_source(text, NAMES, mode="array")
    got = eval(arr_src, {"np": np, "math": math, "__builtins__": {}}, {"x": np.float64(xv), "y": np.float64(yv), "z": np.float64(zv)})  # noqa: S307 - generated from the validated tree
    assert float(got) == pytest.approx(want, rel=1e-6, abs=1e-9)
    scal_src = to_python_source(text, NAMES, mode="scalar")
    try:
        got = eval(scal_src, {"np": np, "math": math, "__builtins__": {"abs": abs, "min": min, "max": max, "float": float}},  # noqa: S307
                   {"x": np.float64(xv), "y": np.float64(yv), "z": np.float64(zv)})  # float64: (-1)**pi is nan, not complex
    except (ValueError, ZeroDivisionError, OverflowError):
        return  # math functions raise where numpy gives nan/inf
    except TypeError as exc:  # a complex from a negative literal to a fractional literal power (Python's own
        assert "complex" in str(exc), exc  # arithmetic) reached a math function; numba gives nan there
        return
    if isinstance(got, complex):  # a negative literal to a fractional literal power, evaluated by Python itself:
        return  # numba (the scalar source's consumer) and C's pow give nan there, as numpy does
    if math.isfinite(float(got)):
        assert float(got) == pytest.approx(want, rel=1e-6, abs=1e-9)


def test_source_renames_and_is_regenerated():
    src = to_python_source("-k/m1 * (x1 - x2) + where(x1 > 2, 1, 0)", ["k", "m1", "x1", "x2"],
                           rename={"x1": "s[0]", "x2": "s[1]"})
    assert "s[0]" in src and "s[1]" in src and "x1" not in src
    assert "math" not in src
    assert to_python_source("sqrt(x) + min(x, 2)", ["x"]) == "(math.sqrt(x) + min(x, 2.0))"
    assert to_python_source("x ** 2", ["x"], mode="array") == "(x ** np.float64(2.0))"
    with pytest.raises(SpecError, match="rename"):
        to_python_source("x", ["x"], rename={"q": "1"})
    with pytest.raises(SpecError):
        to_python_source("__import__('os')", ["x"])


def test_generated_source_compiles_with_numba():
    import numba
    rhs = {"x1": "v1", "v1": "(-k * (x1 - x2)) / m1", "x2": "v2", "v2": "(k * (x1 - x2) + clip(u, -1, 1)) / m2"}
    names = ["x1", "v1", "x2", "v2", "u", "k", "m1", "m2"]
    rename = {"x1": "s[0]", "v1": "s[1]", "x2": "s[2]", "v2": "s[3]", "u": "u", "k": "p[0]", "m1": "p[1]", "m2": "p[2]"}
    body = ", ".join(to_python_source(rhs[n], names, rename=rename) for n in ["x1", "v1", "x2", "v2"])
    src = f"def f(s, u, p):\n    return np.array([{body}])\n"
    ns = {"np": np, "math": math}
    exec(compile(src, "<generated>", "exec"), ns)  # noqa: S102 - generated from validated trees
    f = numba.njit(ns["f"])
    out = f(np.array([0.0, 1.0, 0.5, 0.0]), 3.0, np.array([250.0, 1.0, 2.0]))
    np.testing.assert_allclose(out, [1.0, 125.0, 0.0, (-125.0 + 1.0) / 2.0])
