"""One individual of a batch, as the kernel entry (``templates/batch_kernel.py.tmpl``) runs it on a thread.

Threads call the entry from Python, and every call unboxes its own array structures (own reference counts), so
the views taken here are private to the thread: no atomic reference-count traffic between threads on shared
arrays, which under ``prange`` cost a 70x slowdown unless every array was copied first.

``run_individual`` and ``simulate_one`` are inlined into the entry (numba ``inline="always"``) rather than
called: numba compiles each called function into its own library and, on linking, optimises and emits again
everything below it, so every wrapper level between the entry and the integrator costs about a tenth of the
whole compile (measured: bench/bench_compile.py, docs/benchmarks.md).
"""

from __future__ import annotations

import numpy as np

from gfstool.fis.fast import WORK
from gfstool.sim.control import jit_inline
from gfstool.sim.driver import simulate_one
from gfstool.sim.settings import Controller


@jit_inline
def run_individual(rhs, p, job, tab, st, out):
    """Simulation p of the ``Batch`` job into row p of the ``Outputs`` out."""
    s = job.fis
    ctl = Controller(s, job.ip[p], job.op[p], job.cons[p], job.in_idx, job.out_idx, job.u_lo, job.u_hi,
                     job.u_def, np.empty(job.in_idx.shape[0]), np.empty(job.out_idx.shape[0]),
                     np.empty(s.ints[WORK]))
    out.nrec[p] = simulate_one(rhs, ctl, job.pp[p], job.x0[p], tab, st, job.stop_idx, out.res[p], out.ymax[p],
                               out.yfin[p], out.effort[p], out.rec[p], job.amat[p])
