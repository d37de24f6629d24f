"""One FIS at many rows through the numba kernel, counting the outputs no rule fired (``gfstool eval``).

``evaluate_rows(compiled, x (B, n_in)) -> (y (B, n_out), n_empty)``: ``fis_eval`` at every row, ``prange``
over chunks of rows; equal to ``gfstool.fis.evaluate_with_info`` (to rounding) with the no-fire flags
summed (and computed by it for a FIS with function terms).
"""

from __future__ import annotations

import numba as nb
import numpy as np

from gfstool.fis.compiled import CompiledFis
from gfstool.fis.fast import WORK, fast_params, fast_structure, fis_eval, private_copy


@nb.njit(cache=True, parallel=True, error_model="numpy")
def _eval_rows(s, ip, op, cons, x, y, nchunk):
    """``fis_eval`` at every row of ``x (B, n_in)`` into ``y (B, n_out)`` (one individual), ``prange`` over
    ``nchunk`` chunks; returns the number of output values that no rule fired."""
    B = x.shape[0]
    empties = np.zeros(nchunk, dtype=np.int64)
    for ci in nb.prange(nchunk):
        sp = private_copy(s)
        work = np.empty(sp.ints[WORK])
        ipp, opp, cp = ip[0].copy(), op[0].copy(), cons[0].copy()
        xb = np.empty(x.shape[1])
        yb = np.empty(y.shape[1])
        n = 0
        for b in range(ci * B // nchunk, (ci + 1) * B // nchunk):
            for i in range(xb.shape[0]):
                xb[i] = x[b, i]
            n += fis_eval(sp, ipp, opp, cp, xb, yb, work)
            for o in range(yb.shape[0]):
                y[b, o] = yb[o]
        empties[ci] = n
    return empties.sum()


def evaluate_rows(c: CompiledFis, x: np.ndarray) -> tuple[np.ndarray, int]:
    """The FIS (its own parameters) at every row: ``(y (B, n_out), number of output values no rule fired)``.
    A FIS the kernel does not compute (function terms, which it cannot call; outputs with their own resolution)
    is evaluated by the numpy evaluator."""
    x = np.ascontiguousarray(x, dtype=float)
    if c.in_funcs or c.out_funcs or np.any(c.out_res != c.resolution):
        from gfstool.fis import evaluate_with_info

        y, no_fire = evaluate_with_info(c, None, x)
        return y, int(no_fire.sum())
    y = np.empty((len(x), c.n_out))
    nchunk = max(1, min(len(x), 16 * nb.get_num_threads()))
    if not len(x):
        return y, 0
    from gfstool.sim.notice import compiling_unless_cached  # inside: fis kernels do not depend on gfstool/sim

    with compiling_unless_cached(_eval_rows, "FIS evaluator"):
        n_empty = _eval_rows(fast_structure(c), *fast_params(c.params(1)), x, y, nchunk)
    return y, int(n_empty)


__all__ = ["evaluate_rows"]
