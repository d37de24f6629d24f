"""Which optional phases of the integration loop a batch kernel compiles, so that a spec pays only for its own.

A phase is a call of ``gfstool.sim.driver.simulate_one`` that whole specs never take: the adaptive step (with
its initial step), the classic RK4 step, the exact hold and the linear tail. ``phases_of(st)`` is the bit set a
run's ``Settings`` can reach. The generated kernel entry (``templates/batch_kernel.py.tmpl``) passes that set
to the driver as a module-level constant, which numba types as a literal; the driver calls each phase through
``maybe(phases, bit, phase)(args...)``-style overloads below (``maybe_rk4_step`` etc.) that resolve, at typing
time, to the phase itself when its bit is set and to a stub of the same return type otherwise. A stubbed phase
and everything below it is never typed, lowered or optimised. A driver call without ``phases`` (or with a
non-literal one) compiles every phase (``PH_ALL``).

The stubs are unreachable: the driver takes a phase only under the same conditions ``phases_of`` tests (kept
side by side here). Measured effect: bench/bench_compile.py, docs/benchmarks.md ("Cold compile").
"""

from __future__ import annotations

import inspect

from numba import types
from numba.extending import overload

from gfstool.sim.hold import exact_hold
from gfstool.sim.settings import M_RK4, M_ZOH, ST_SMALL_STEP
from gfstool.sim.stepping import adaptive_step, initial_step, rk4_step
from gfstool.sim.tail import tail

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


def _bits(phases) -> int | None:
    """The bit set a ``phases`` argument type stands for: a literal's value, an omitted argument's default;
    None for a plain integer (numba then retries with the literal)."""
    if isinstance(phases, types.Omitted):
        return int(phases.value)
    if isinstance(phases, types.IntegerLiteral):
        return int(phases.literal_value)
    return None


def _phase(bit: int, real, stub: str):
    """``maybe_<real>(phases, <real's parameters>)``: ``real(...)`` when ``bit`` is in ``phases``, else the
    expression ``stub`` of those parameters (same return type). The three functions are written out with the
    real parameter names because numba inlines an overload only without star arguments."""
    args = ", ".join(inspect.signature(real.py_func).parameters)
    ns = {"real": real, "ST_SMALL_STEP": ST_SMALL_STEP}
    exec(f"def maybe(phases, {args}):\n    raise NotImplementedError('a selector for compiled code')\n"
         f"def on(phases, {args}):\n    return real({args})\n"
         f"def off(phases, {args}):\n    return {stub}\n"
         f"def select(phases, {args}):\n    return choose(phases)\n", ns)

    def choose(phases):
        bits = _bits(phases)
        if bits is None:
            return None
        return ns["on"] if bits & bit else ns["off"]

    ns["choose"] = choose
    maybe = ns["maybe"]
    maybe.__name__ = maybe.__qualname__ = f"maybe_{real.__name__}"
    overload(maybe, prefer_literal=True, inline="always")(ns["select"])
    return maybe


maybe_initial_step = _phase(PH_ADAPTIVE, initial_step, "0.0")
maybe_adaptive_step = _phase(PH_ADAPTIVE, adaptive_step, "ST_SMALL_STEP, 0.0, t, 0.0, 0, 0")
maybe_rk4_step = _phase(PH_RK4, rk4_step, "None")
maybe_exact_hold = _phase(PH_HOLD, exact_hold, "0, t, nrec")
maybe_tail = _phase(PH_TAIL, tail, "0, t, -1.0, 0")
