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


def _globals_loaded(fn) -> set[str]:
    return {i.argval for i in dis.get_instructions(fn.py_func) if i.opname == "LOAD_GLOBAL"}


def test_phases_are_global_names_of_the_driver():
    """The stubs reach the driver through its module's globals: simulate_one, or a driver function it calls,
    must call every phase by its module-level name."""
    names = _globals_loaded(driver.simulate_one)
    helpers = [getattr(driver, k) for k in names if getattr(getattr(driver, k, None), "py_func", None) is not None
               and getattr(driver, k).py_func.__module__ == driver.__name__]
    for fn in helpers:
        names |= _globals_loaded(fn)
    assert {name for stubs in phases.STUBS.values() for name in stubs} <= names


def test_cart_driver_binds_the_rk4_stub_only():
    cart = PH_ADAPTIVE | PH_HOLD | PH_TAIL
    g = phases.driver_for(cart).py_func.__globals__
    step = g["_step"].py_func.__globals__  # the copy of the driver's step, calling the stub
    assert step["rk4_step"] is phases._no_rk4_step and step["adaptive_step"] is driver.adaptive_step
    assert g["_step"] is not driver._step
    assert g["tail"] is driver.tail and g["exact_hold"] is driver.exact_hold
    assert g["initial_step"] is driver.initial_step
    assert phases.driver_for(PH_ALL) is driver.simulate_one


@nb.njit
def _real(x):
    return x + 1.0


@nb.njit
def _stub(x):
    return -1.0


@nb.njit(inline="always")
def _inner(x):
    return _real(x)


_inner_stubbed = phases.clone_inline(_inner, {"_real": _stub})


@nb.njit
def _probe(x):
    return _inner_stubbed(x)


def test_a_stubbed_phase_is_never_compiled():
    """Inlined (as simulate_one into the entry), the copy calls the stub and the phase is never compiled."""
    assert _probe(1.0) == -1.0
    assert _real.signatures == []
    assert _inner(1.0) == 2.0
    assert len(_real.signatures) == 1
