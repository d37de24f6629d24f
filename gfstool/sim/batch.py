"""One individual of a batch, as the kernel entry (``templates/batch_kernel.py.tmpl``) runs it on a thread:
private copies of every array it reads, one simulation, the results written into row p of the outputs.

``run_individual`` and ``simulate_one`` are inlined into the entry (numba ``inline="always"``) rather than
called: numba compiles each called function into its own library and, on linking, optimises and emits again
everything below it, so every wrapper level between the entry and the integrator costs about a tenth of the
whole compile (measured: bench/bench_compile.py, docs/benchmarks.md).
"""

from __future__ import annotations

import numpy as np

from gfstool.fis.fast import WORK, private_copy
from gfstool.sim.control import jit, jit_inline
from gfstool.sim.driver import simulate_one
from gfstool.sim.rk import Tableau
from gfstool.sim.settings import Controller


@jit
def _copy_tableau(tab):
    return Tableau(tab.A.copy(), tab.B.copy(), tab.C.copy(), tab.E3.copy(), tab.E5.copy(), tab.D.copy(),
                   tab.A45.copy(), tab.B45.copy(), tab.C45.copy(), tab.E45.copy())


@jit_inline
def run_individual(rhs, fis_fn, p, job, tab, st, out):
    """Simulation p of the ``Batch`` job into row p of the ``Outputs`` out (``fis_fn``: the FIS evaluator as a
    first-class function, see ``Controller``). Private copies of everything:
    shared arrays share reference counts, and the atomic traffic on them between threads costs far more than
    the copies (see fis.fast.private_copy)."""
    s = private_copy(job.fis)
    ctl = Controller(fis_fn, s, job.ip[p].copy(), job.op[p].copy(), job.cons[p].copy(), job.in_idx.copy(),
                     job.out_idx.copy(), job.u_lo.copy(), job.u_hi.copy(), job.u_def.copy(),
                     np.empty(job.in_idx.shape[0]), np.empty(job.out_idx.shape[0]), np.empty(s.ints[WORK]))
    n = out.ymax.shape[1]
    nu = out.effort.shape[1]
    res = np.zeros(out.res.shape[1])
    ymax = np.zeros(n)
    yfin = np.zeros(n)
    eff = np.zeros(nu)
    rec = np.zeros((out.rec.shape[1], out.rec.shape[2]))
    nr = simulate_one(rhs, ctl, job.pp[p].copy(), job.x0[p].copy(), _copy_tableau(tab), st, job.stop_idx.copy(),
                      res, ymax, yfin, eff, rec, job.amat[p].copy())
    for r in range(res.shape[0]):
        out.res[p, r] = res[r]
    for i in range(n):
        out.ymax[p, i] = ymax[i]
        out.yfin[p, i] = yfin[i]
    for j in range(nu):
        out.effort[p, j] = eff[j]
    for k in range(nr):
        for c in range(rec.shape[1]):
            out.rec[p, k, c] = rec[k, c]
    out.nrec[p] = nr
