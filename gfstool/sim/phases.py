"""Which optional phases of the integration loop, and which evaluator of the FIS kernel, a batch kernel compiles,
so that a spec pays only for its own.

A phase is a call of ``gfstool.sim.driver.simulate_one`` that whole specs never take: the adaptive step (with
its initial step), the classic RK4 step, the exact hold and the linear tail. ``phases_of(st)`` is the bit set a
run's ``Settings`` can reach. A FIS path is the evaluator ``gfstool.fis.fast.fis_eval`` takes for a FIS
structure (shared by every individual of a batch): general (registry MF types and operators, per-output
engines, chains, hedges), classic Sugeno/wtaver, classic Mamdani on its grid or by the exact centroid;
``fis_paths(ints)`` is the one of a ``FastFis``. ``driver_for(phases, fis)`` is
``gfstool.sim.driver.simulate_one`` with, for every phase and every FIS function outside the sets, a stub of
the same signature and return type swapped in by ``rebind`` (``gfstool.sim.rebind``): every numba function
on the way from the entry to a stubbed one is copied with globals naming the copies below it. The generated
kernel entry (``templates/batch_kernel.py.tmpl``) is the one of its ``PHASES`` and ``FIS_PATHS`` (``entry_for``), so a
stubbed function and everything below it is never typed, lowered or optimised (the cart: neither the RK4 step
nor the general, Sugeno/wtaver and grid FIS evaluators).

The stubs are unreachable: the driver takes a phase only under the conditions ``phases_of`` tests, and
``fis_eval`` a path only under those of ``fis_paths`` (kept side by side here); a FIS stub returns NaN, so that
a wrong choice would show as a non-finite run. Measured effect: bench/bench_compile.py, docs/benchmarks.md
("Cold compile").
"""

from __future__ import annotations

import types

import numba as nb
import numpy as np

from gfstool.fis import compiled as FC
from gfstool.fis import fast as F
from gfstool.sim import driver
from gfstool.sim.control import jit
from gfstool.sim.rebind import clone_inline, rebind  # noqa: F401  (clone_inline: re-exported)
from gfstool.sim.settings import M_RK4, M_ZOH, ST_SMALL_STEP

PH_ADAPTIVE, PH_RK4, PH_HOLD, PH_TAIL = 1, 2, 4, 8
PH_ALL = PH_ADAPTIVE | PH_RK4 | PH_HOLD | PH_TAIL
PHASE_NAMES = {PH_ADAPTIVE: "adaptive step", PH_RK4: "rk4 step", PH_HOLD: "exact hold", PH_TAIL: "linear tail"}


def phases_of(st) -> int:
    """The phases a run with ``Settings`` st can take (the driver's conditions: ``quiet_ok`` = adaptive, not
    zoh, autonomous plant, for the exact hold and the linear tail)."""
    ph = PH_RK4 if st.method == M_RK4 else PH_ADAPTIVE
    quiet_ok = st.method != M_RK4 and st.method != M_ZOH and bool(st.autonomous)
    if st.exact_hold and quiet_ok:
        ph |= PH_HOLD
    if st.tail and quiet_ok:
        ph |= PH_TAIL
    return ph


def phase_names(phases: int) -> tuple[str, ...]:
    """The names of the phases in a bit set, in bit order."""
    return tuple(name for bit, name in PHASE_NAMES.items() if phases & bit)


@jit
def _no_initial_step(rhs, ctl, pp, t0, y0, f0, t_bound, max_step, order, rtol, atol, hold, uh, y1, f1, u1):
    return 0.0


@jit
def _no_adaptive_step(rhs, ctl, pp, method, tab, Am, Bm, Cm, ns, expo, t, y, h_abs, t_bound, max_step, rtol, atol,
                      K, U, ytmp, ynew, hold, uh):
    return ST_SMALL_STEP, 0.0, t, 0.0, 0, 0


@jit
def _no_rk4_step(rhs, ctl, pp, t, y, h, K, U, ns, ytmp, ynew, effort):
    return None


@jit
def _no_exact_hold(ctl, A, t, y, f0, u0, t_end, track, target, band, stop_idx, stop_limit, ymax, effort, rec, nrec):
    return 0, t, nrec


@jit
def _no_tail(rhs, ctl, pp, t, y, f0, u0, t_end, track, target, band, stop_idx, stop_limit, ymax, effort):
    return 0, t, -1.0, 0


#: the driver's global name of each phase function, and its stub
STUBS = {PH_ADAPTIVE: {"initial_step": _no_initial_step, "adaptive_step": _no_adaptive_step},
         PH_RK4: {"rk4_step": _no_rk4_step}, PH_HOLD: {"exact_hold": _no_exact_hold}, PH_TAIL: {"tail": _no_tail}}


# ---- FIS paths: which evaluator of gfstool.fis.fast.fis_eval a spec's FIS takes (its structure, shared by
# every individual of a batch, decides: FastFis.ints). Each stub has its function's signature and returns
# NaN, so that a wrongly chosen set shows as a non-finite run, never as a plausible number.
FIS_GENERAL, FIS_WEIGHTED, FIS_GRID, FIS_EXACT = 1, 2, 4, 8
FIS_ALL = FIS_GENERAL | FIS_WEIGHTED | FIS_GRID | FIS_EXACT
FIS_NAMES = {FIS_GENERAL: "general FIS", FIS_WEIGHTED: "classic Sugeno/wtaver FIS", FIS_GRID: "classic grid FIS",
             FIS_EXACT: "classic exact-centroid FIS"}


def fis_paths(ints) -> int:
    """The path ``fis_eval`` takes for a FIS of structure ints (``FastFis.ints``): beyond the classic set
    (registry MF types and operators, per-output engines, chained outputs, hedges) the general evaluator;
    classic Sugeno or wtaver ``_eval_classic``; classic Mamdani ``_eval_grid``, by the exact centroid or on
    the grid (``fis_eval``'s and ``_mamdani_out``'s conditions)."""
    if ints[F.EXTRA]:
        return FIS_GENERAL
    if ints[F.SUGENO] or ints[F.DEFUZZ] == FC.WTAVER:
        return FIS_WEIGHTED
    return FIS_EXACT if ints[F.EXACT] else FIS_GRID


_stub = nb.njit(error_model="numpy", inline="always")


@_stub
def _no_eval_general(s, ip, op, cons, x, y, work):
    y[:] = np.nan
    return y.shape[0]


@_stub
def _no_eval_classic(ints, in_type, in_var, in_start, ante, neg, conn, weight, in_range, out_type, out_start,
                     default, ip, op, cons, x, y, work):
    y[:] = np.nan
    return y.shape[0]


@_stub
def _no_eval_grid(ints, in_type, in_var, in_start, ante, neg, conn, weight, in_range, out_type, out_start,
                  out_range, grid, default, ip, op, cons, x, y, work):
    y[:] = np.nan
    return y.shape[0]


@_stub
def _no_grid_any(ints, out_type, grid, op, cons, o, work, o_w, o_act, o_g, o_muk, s0, K, R, agg, imp):
    for n in range(ints[F.RES]):
        work[o_g + n] = np.nan


@_stub
def _no_wtaver_out(out_type, out_start, op, cons, o, work, o_w, o_act, R, agg):
    return np.nan, False


@_stub
def _no_exact_centroid(out_type, op, s0, K, lo, hi, imp_prod, work, o_act, o_lm, o_lk, o_c):
    return np.nan, False


@_stub
def _no_grid_point(cons, o, work, o_w, o_act, o_muk, K, R, agg, imp_prod, general):
    return np.nan


@_stub
def _no_grid_defuzz(grid, o, N, work, o_g, defz):
    return np.nan, False


#: gfstool.fis.fast's function, its stub, and the FIS paths that reach it
FIS_STUBS = {"_eval_general": (_no_eval_general, FIS_GENERAL), "_eval_classic": (_no_eval_classic, FIS_WEIGHTED),
             "_eval_grid": (_no_eval_grid, FIS_GRID | FIS_EXACT), "_grid_any": (_no_grid_any, FIS_GENERAL),
             "_wtaver_out": (_no_wtaver_out, FIS_WEIGHTED | FIS_GENERAL),
             "_exact_centroid": (_no_exact_centroid, FIS_EXACT | FIS_GENERAL),
             "_grid_point": (_no_grid_point, FIS_GRID | FIS_GENERAL),
             "_grid_defuzz": (_no_grid_defuzz, FIS_GRID | FIS_GENERAL)}


def fis_stubs(fis: int) -> dict:
    """{fis_eval's function: its stub} for the functions that none of the FIS paths ``fis`` reaches."""
    return {getattr(F, name): stub for name, (stub, reach) in FIS_STUBS.items() if not fis & reach}


def fis_names(fis: int) -> tuple[str, ...]:
    """The names of the FIS paths in a bit set, in bit order."""
    return tuple(name for bit, name in FIS_NAMES.items() if fis & bit)


_RUN: dict = {}


def _phase_stubs(phases: int) -> dict:
    """{the driver's phase function: its stub} for the phases outside ``phases``."""
    g = driver.simulate_one.py_func.__globals__
    return {g[name]: stub for bit, stubs in STUBS.items() if not phases & bit for name, stub in stubs.items()}


def driver_for(phases: int, fis: int = FIS_ALL):
    """``gfstool.sim.driver.simulate_one`` with the phases outside ``phases`` and the FIS paths outside ``fis``
    stubbed (``simulate_one`` itself for PH_ALL, FIS_ALL; one per set, kept)."""
    key = (phases, fis)
    got = _RUN.get(key)
    if got is None:
        got = _RUN[key] = rebind(driver.simulate_one, {**_phase_stubs(phases), **fis_stubs(fis)})
    return got


def entry_for(phases: int, fis: int, filename: str | None, module: str, cache: bool):
    """The batch kernel entry ``simulate_individual(rhs, p, job, tab, st, out)`` of a generated module:
    ``driver_for(phases, fis)`` compiled as a function of that module itself (its code object renamed and
    pointed at ``filename``, so that numba caches it beside the generated file, named and stamped by it), not
    inlined into a wrapper there: numba's IR inlining deep-copies the callee's blocks, each with the whole
    scope, about 1.2 s CPU for the driver at every inlining level (docs/benchmarks.md, "Cold compile")."""
    py = driver_for(phases, fis).py_func
    names = {"co_name": "simulate_individual"}
    if hasattr(py.__code__, "co_qualname"):
        names["co_qualname"] = "simulate_individual"
    if filename:
        names["co_filename"] = filename
    f = types.FunctionType(py.__code__.replace(**names), py.__globals__, "simulate_individual", py.__defaults__,
                           py.__closure__)
    f.__qualname__, f.__module__, f.__doc__ = "simulate_individual", module, py.__doc__
    return nb.njit(nogil=True, error_model="numpy", cache=cache)(f)
