"""A batch kernel compiles only the integrator phases its spec can take (gfstool.sim.phases): the phase set of
specs/cart.yaml, the selectors resolving to the phase or its stub at typing time, and the driver calling every
optional phase through them."""

from __future__ import annotations

import dis
from pathlib import Path

import numba as nb
import pytest

from gfstool.cases.cart import load_cart_case
from gfstool.sim import driver, phases
from gfstool.sim import kernel as kn
from gfstool.sim.phases import PH_ADAPTIVE, PH_ALL, PH_HOLD, PH_RK4, PH_TAIL, phase_names, phases_of
from gfstool.sim.settings import METHODS, Settings


def _settings(method="dop853", exact_hold=False, tail=False, autonomous=True) -> Settings:
    return Settings(method=METHODS[method], rtol=1e-10, atol=1e-10, dt=0.01, t_end=1.0, max_step=1.0,
                    max_steps=10, target=0.0, band=1.0, track=-1, stop_limit=1.0, autonomous=autonomous,
                    exact_hold=exact_hold, tail=tail, tail_quiet=1e-6)


def test_cart_spec_compiles_no_rk4_step():
    """specs/cart.yaml (dop853, exact hold, linear tail) needs the adaptive step, the hold and the tail, and not
    the RK4 step; its kernel is rendered with that set."""
    case = load_cart_case(Path(__file__).resolve().parents[2] / "specs" / "cart.yaml")
    sim = case.sim
    st = _settings(sim.method, sim.exact_hold, sim.tail == "linear", case.plant.autonomous)
    ph = phases_of(st)
    assert ph == PH_ADAPTIVE | PH_HOLD | PH_TAIL
    assert phase_names(ph) == ("adaptive step", "exact hold", "linear tail")
    assert f"PHASES = {ph}\n" in kn.kernel_source(ph)


@pytest.mark.parametrize("kw, want", [
    ({"method": "rk4", "exact_hold": True, "tail": True}, PH_RK4),  # hold and tail need an adaptive method
    ({"method": "zoh", "exact_hold": True, "tail": True}, PH_ADAPTIVE),  # ... and a controller in every stage
    ({"method": "rk45", "tail": True}, PH_ADAPTIVE | PH_TAIL),
    ({"method": "dop853", "exact_hold": True, "tail": True, "autonomous": False}, PH_ADAPTIVE),
    ({"method": "dop853"}, PH_ADAPTIVE),
])
def test_phases_follow_the_drivers_conditions(kw, want):
    assert phases_of(_settings(**kw)) == want


def test_driver_calls_optional_phases_only_through_the_selectors():
    """A direct call of a phase in simulate_one would compile it for every spec."""
    names = {i.argval for i in dis.get_instructions(driver.simulate_one.py_func) if i.opname == "LOAD_GLOBAL"}
    assert not names & {"initial_step", "adaptive_step", "rk4_step", "exact_hold", "tail"}
    assert {"maybe_initial_step", "maybe_adaptive_step", "maybe_rk4_step", "maybe_exact_hold", "maybe_tail"} <= names


@nb.njit
def _real(x):
    return x + 1.0


_maybe_real = phases._phase(PH_TAIL, _real, "-1.0")


@nb.njit(inline="always")
def _inner(x, phases=PH_ALL):
    return _maybe_real(phases, x)


_WITHOUT_TAIL = PH_ADAPTIVE | PH_HOLD


@nb.njit
def _probe_without(x):
    return _inner(x, _WITHOUT_TAIL)  # a module constant, as in the generated kernel entry


@nb.njit
def _probe_default(x):
    return _inner(x)


def test_selector_resolves_at_typing_time():
    """Through an inlined function (as simulate_one), a constant phase set without the bit gives the stub and
    the phase is never compiled; the default compiles it."""
    assert _probe_without(1.0) == -1.0
    assert _real.signatures == []
    assert _probe_default(1.0) == 2.0
    assert len(_real.signatures) == 1
