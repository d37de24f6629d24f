"""Which optional phases of the integration loop a batch kernel compiles, so that a spec pays only for its own.

A phase is a call of ``gfstool.sim.driver.simulate_one`` that whole specs never take: the adaptive step (with
its initial step), the classic RK4 step, the exact hold and the linear tail. ``phases_of(st)`` is the bit set a
run's ``Settings`` can reach. ``run_individual_for(phases)`` is ``gfstool.sim.batch.run_individual`` calling a
copy of ``simulate_one`` whose module globals name, for every phase outside the set, a stub of the same
signature and return type (the driver's source is not touched: numba reads a function's globals when it
inlines it). The generated kernel entry (``templates/batch_kernel.py.tmpl``) calls the one of its ``PHASES``, so a
stubbed phase and everything below it is never typed, lowered or optimised.

The stubs are unreachable: the driver takes a phase only under the conditions ``phases_of`` tests (kept side by
side here). Measured effect: bench/bench_compile.py, docs/benchmarks.md ("Cold compile").
"""

from __future__ import annotations

import types

import numba as nb

from gfstool.sim import batch, driver
from gfstool.sim.control import jit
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


def clone_inline(fn, replace: dict):
    """An ``inline="always"`` copy of the numba function ``fn`` whose globals ``replace`` overrides."""
    py = fn.py_func
    g = dict(py.__globals__)
    g.update(replace)
    f = types.FunctionType(py.__code__, g, py.__name__, py.__defaults__, py.__closure__)
    f.__qualname__, f.__doc__, f.__module__ = py.__qualname__, py.__doc__, py.__module__
    return nb.njit(error_model="numpy", inline="always")(f)


_RUN: dict = {}


def driver_for(phases: int):
    """``simulate_one`` with the phases outside ``phases`` stubbed (``simulate_one`` itself for PH_ALL)."""
    replace = {name: stub for bit, stubs in STUBS.items() if not phases & bit for name, stub in stubs.items()}
    return clone_inline(driver.simulate_one, replace) if replace else driver.simulate_one


def run_individual_for(phases: int):
    """``gfstool.sim.batch.run_individual`` on ``driver_for(phases)`` (one per set, kept)."""
    got = _RUN.get(phases)
    if got is None:
        got = _RUN[phases] = clone_inline(batch.run_individual, {"simulate_one": driver_for(phases)})
    return got
