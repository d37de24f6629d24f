"""Numba functions with other callees: a copy of a jitted function whose module globals name other jitted
functions, so that one source serves several compiled variants.

numba reads a function's globals when it compiles or inlines it, so a copy of the Python function (same code
object, a globals dict with some names replaced) compiles to the variant; the sources are not touched. Used
by ``gfstool.sim.phases`` (the two-cart kernel with the phases and FIS paths it never takes stubbed) and by
``gfstool.sim.ode_kernel`` (``gfstool.sim.stepping``'s steps on the ``case: ode`` closed-loop derivative).
"""

from __future__ import annotations

import types

import numba as nb
from numba.core.dispatcher import Dispatcher


def clone_inline(fn, replace: dict):
    """An ``inline="always"`` copy of the numba function ``fn`` whose globals ``replace`` overrides."""
    return _clone(fn, replace, {"error_model": "numpy", "inline": "always"})


def _clone(fn, replace: dict, options: dict):
    py = fn.py_func
    g = dict(py.__globals__)
    g.update(replace)
    f = types.FunctionType(py.__code__, g, py.__name__, py.__defaults__, py.__closure__)
    f.__qualname__, f.__doc__, f.__module__ = py.__qualname__, py.__doc__, py.__module__
    return nb.njit(**options)(f)


def _global_names(code) -> set[str]:
    names = set(code.co_names)
    for const in code.co_consts:
        if isinstance(const, types.CodeType):
            names |= _global_names(const)
    return names


def rebind(fn, replace: dict, memo: dict | None = None):
    """``fn`` with every numba function it reaches (through module globals, transitively) that is a key of
    ``replace`` swapped for its value: ``fn`` itself when it reaches none, else a copy (same options, not cached
    on its own: the cached entry that calls it is) whose globals name the rebound callees. Shared callees get
    one copy (per ``memo``: pass one dict to rebind several functions onto the same copies)."""
    memo = {} if memo is None else memo
    if fn in replace:
        return replace[fn]
    got = memo.get(id(fn))
    if got is not None:
        return got
    memo[id(fn)] = fn  # the kernels are not recursive; this only ends a cycle
    g = fn.py_func.__globals__
    new = {}
    for name in _global_names(fn.py_func.__code__):
        v = g.get(name)
        if isinstance(v, Dispatcher):
            r = rebind(v, replace, memo)
            if r is not v:
                new[name] = r
    if new:
        options = {k: v for k, v in fn.targetoptions.items() if k not in ("cache", "nopython")}
        memo[id(fn)] = _clone(fn, new, options)
    return memo[id(fn)]
