"""gfstool.sim.ode_exact's kernel runs without numba's reference counting (issue 11: the atomic reference counts of
the arrays read from its tuples were 64 % of its samples; without them a dc_motor generation is 3x faster,
docs/benchmarks.md): the kernel and the FIS call it reaches are compiled NRT-free, it allocates nothing
itself, and the NRT-free FIS gives the numbers of the ordinary one."""

from __future__ import annotations

import numpy as np
from numba.core.runtime import rtsys

from gfstool.experiment import load_experiment
from gfstool.fis.compiled import compile_fis
from gfstool.sim import ode_control, ode_exact as oe

DC = "examples/dc_motor.yaml"


def _fis_of(fn):
    """The ``_fis`` dispatcher that ``fn`` (a sampled-controller dispatcher) reaches through fis_outputs."""
    return fn.py_func.__globals__["fis_outputs"].py_func.__globals__["_fis"]


def test_the_kernel_and_its_fis_call_are_compiled_without_nrt():
    assert oe.simulate_exact.targetoptions.get("_nrt") is False
    free = _fis_of(ode_control.sample_free)
    assert free.targetoptions.get("_nrt") is False
    assert _fis_of(ode_control.sample_inline) is ode_control._fis  # simulate_ode's keeps the ordinary one
    assert ode_control._fis.targetoptions.get("_nrt") is not False


def test_allocations_do_not_grow_with_the_horizon(repo):
    """The batch allocates per simulation (its tuples and ``_scratch``), the kernel nothing per control period:
    the NRT allocation count of a run is the same for a 0.1 s and a 0.4 s horizon."""
    from numba.core.runtime import _nrt_python

    was = _nrt_python.memsys_stats_enabled()
    _nrt_python.memsys_enable_stats()
    try:
        counts = [_allocations(repo, horizon) for horizon in ("0.1", "0.4")]
    finally:
        if not was:
            _nrt_python.memsys_disable_stats()
    assert counts[0] == counts[1]


def _allocations(repo, horizon: str) -> int:
    """NRT allocations of one run of the dc_motor example (kernels compiled or loaded first)."""
    case = load_experiment(str(repo / DC), [f"sim.horizon={horizon}"]).load_case()
    c = compile_fis(case.spec.fis)
    case.loop.run(c, c.params(1))  # compile or load, then count one run
    before = rtsys.get_allocation_stats()
    run = case.loop.run(c, c.params(1))
    after = rtsys.get_allocation_stats()
    assert np.all(np.isfinite(run.cost))
    return after.alloc - before.alloc
