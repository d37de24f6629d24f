"""The closed-loop kernels' entry point: the generated, disk-cached parallel batch kernel and its constants.

The kernels, by concern: ``settings`` (what travels in: named tuples, status and result layout), ``control``
(controller block and closed-loop derivative), ``stepping`` (Runge-Kutta steps), ``dense`` (dense output and
the searches on it), ``monitors`` (maxima, band settling, recorded rows), ``expm`` (the matrix-exponential step),
``hold`` (exact hold), ``tail`` (linear tail) and ``driver`` (simulation p of a batch, the entry's body).
``templates/batch_kernel.py.tmpl`` is the entry ``simulate_individual(rhs, p, job, tab, st, out)``; it is
written into the kernel cache (``gfstool.plants.ode.cache_dir``) and imported from there, so that numba
caches the whole compiled kernel on disk and a later process loads it instead of compiling
(``kernel_is_cached``). There is one entry per set of integrator phases (``gfstool.sim.phases``): a run
compiles only the phases its settings can take (a dop853 spec with exact hold and tail never compiles the RK4
step) and only the FIS evaluator its FIS takes (the cart's classic exact-centroid FIS: not the general one).
``run_batch`` runs the individuals of a batch on a pool of threads (the kernel releases the GIL), one task per
individual, so that short runs (breaches) and long ones balance over the cores.
"""

from __future__ import annotations

import string
import threading
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numba
import numpy as np

from gfstool.fis.fast import FastFis
from gfstool.sim.phases import FIS_ALL, PH_ALL, fis_names, fis_paths, phase_names, phases_of
from gfstool.sim.settings import (HOLD_DT_NORM, HOLD_MAX_DT, M_DOP853, M_RK4, M_RK45, M_ZOH, METHODS, R_EVENTS,  # noqa: F401
                                  R_N, R_NFEV, R_NREJ, R_NSTEP, R_STATUS, R_T, R_TOUT, R_TSTOP, ST_BREACH,
                                  ST_MAX_STEPS, ST_NONFINITE, ST_OK, ST_REST, ST_SMALL_STEP, ST_TAIL, STATUS_NAMES,
                                  TAIL_CHECK, TAIL_DECAY, TAIL_EVERY, TAIL_MAX_SAMPLES, Batch, Controller, Outputs,
                                  Settings)

TEMPLATE = Path(__file__).with_name("templates") / "batch_kernel.py.tmpl"
#: the modules whose compiled code numba links into the batch kernel: part of the generated file's name (numba's
#: own cache stamp only watches the generated file)
KERNEL_MODULES = ("gfstool.fis.fast", "gfstool.fis.compiled", "gfstool.fis.membership", "gfstool.sim.settings",
                  "gfstool.sim.rk", "gfstool.sim.control", "gfstool.sim.stepping", "gfstool.sim.dense", "gfstool.sim.monitors",
                  "gfstool.sim.expm", "gfstool.sim.hold", "gfstool.sim.tail", "gfstool.sim.driver",
                  "gfstool.sim.phases", "gfstool.sim.rebind", "gfstool.plants.ode")

_MODULE: dict = {}
#: the phases and FIS paths of the last batch run (what ``batch_kernel()`` without arguments returns)
_LAST: list = [PH_ALL, FIS_ALL]


def _kernel_sources() -> str:
    import importlib

    return "\0".join(Path(importlib.import_module(m).__file__).read_text() for m in KERNEL_MODULES)


def kernel_source(phases: int = PH_ALL, fis: int = FIS_ALL) -> str:
    """The batch kernel module's source for a set of integrator phases and FIS paths, rendered from the
    template."""
    return string.Template(TEMPLATE.read_text()).substitute(
        sources=", ".join(KERNEL_MODULES), phases=int(phases), phase_names=", ".join(phase_names(phases)) or "none",
        fis=int(fis), fis_names=", ".join(fis_names(fis)) or "none")


def _key(phases: int | None, fis: int | None) -> tuple[int, int]:
    return (_LAST[0] if phases is None else int(phases)), (_LAST[1] if fis is None else int(fis))


def _module(phases: int | None = None, fis: int | None = None):
    key = _key(phases, fis)
    mod = _MODULE.get(key)
    if mod is None:
        from gfstool.plants.ode import generated_module

        mod = _MODULE[key] = generated_module("batch", kernel_source(*key), _kernel_sources())
    return mod


def batch_kernel(phases: int | None = None, fis: int | None = None):
    """The dispatcher ``simulate_individual(rhs, p, job: Batch, tab: Tableau, st: Settings, out: Outputs)`` with
    the integrator ``phases`` (``gfstool.sim.phases.phases_of``) and the FIS paths ``fis``
    (``gfstool.sim.phases.fis_paths``) compiled in; None: those of the last batch run (all before the first)."""
    return _module(phases, fis).simulate_individual


def kernel_is_cached(phases: int | None = None, fis: int | None = None) -> bool:
    """True when calling the batch kernel (of ``phases`` and ``fis``, as ``batch_kernel``) will not compile it:
    compiled in this process already, or numba's on-disk cache of it exists (its index file)."""
    batch = batch_kernel(phases, fis)
    if batch.signatures:
        return True
    cache = getattr(batch, "_cache", None)  # numba internals, read defensively
    index = getattr(getattr(cache, "_cache_file", None), "_index_path", None)
    if index is None:  # no disk cache (in-memory fallback: compiles every process) or another numba's layout
        return type(cache).__name__ != "NullCache"
    return Path(index).exists()


def cache_location(phases: int | None = None, fis: int | None = None) -> str:
    """Where the compiled kernel is cached (the generated module's directory; "memory" when the cache directory
    is not writable and the module lives in memory only)."""
    path = getattr(_module(phases, fis), "__file__", None)
    return str(Path(path).parent) if path else "memory"


def writable(s: FastFis) -> FastFis:
    """Writable C-contiguous copies of a FIS structure: one array type for every FIS (read-only
    arrays would be another numba type, i.e. another compilation)."""
    return FastFis(*(np.array(a, order="C") for a in s))


_POOL: dict = {}
_POOL_LOCK = threading.Lock()


def threads() -> int:
    """Threads a batch runs on: numba's thread count (``NUMBA_NUM_THREADS``, default the number of cores)."""
    return max(1, int(numba.config.NUMBA_NUM_THREADS))


def _pool(k: int) -> ThreadPoolExecutor:
    with _POOL_LOCK:
        pool = _POOL.get(k)
        if pool is None:
            pool = _POOL[k] = ThreadPoolExecutor(k, thread_name_prefix="gfstool-sim")
        return pool


def run_batch(rhs, job: Batch, tab, st: Settings, out: Outputs) -> None:
    """All P = job.ip.shape[0] simulations of a batch into ``out``, in parallel over ``threads()``, on the kernel
    of the phases ``st`` can take; the first one compiles that kernel when it is not cached yet (with the compile
    notice of ``gfstool.sim.notice``); the kernel has only the FIS evaluator ``job.fis`` takes compiled in."""
    from gfstool.sim.notice import compiling

    phases, fis = phases_of(st), fis_paths(job.fis.ints)
    _LAST[:] = [phases, fis]
    kernel = batch_kernel(phases, fis)
    P = job.ip.shape[0]
    if P == 0:
        return
    first = 0
    if not kernel_is_cached(phases, fis):
        with compiling(cache_location(phases, fis),
                       "closed loop with " + ", ".join(phase_names(phases) + fis_names(fis))):
            kernel(rhs, 0, job, tab, st, out)
        first = 1
    k = min(threads(), P - first)
    if k <= 1:
        for p in range(first, P):
            kernel(rhs, p, job, tab, st, out)
        return
    for _ in _pool(k).map(lambda p: kernel(rhs, p, job, tab, st, out), range(first, P)):
        pass
