"""What travels into the closed-loop kernels: the run's settings, the controller block and the result layout.

Settings and the controller are named tuples (numba passes them as records, fields by name); results leave the
parallel kernel as rows of preallocated arrays, laid out by the ``R_*`` indices.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from gfstool.fis.fast import FastFis

M_DOP853, M_RK45, M_RK4, M_ZOH = 0, 1, 2, 3
METHODS = {"dop853": M_DOP853, "rk45": M_RK45, "rk4": M_RK4, "zoh": M_ZOH}
# result row layout (RES[p])
R_STATUS, R_T, R_TOUT, R_NFEV, R_NSTEP, R_NREJ, R_TSTOP, R_EVENTS = range(8)
R_N = 8
ST_OK, ST_BREACH, ST_REST, ST_SMALL_STEP, ST_NONFINITE, ST_MAX_STEPS, ST_TAIL = range(7)
STATUS_NAMES = {ST_OK: "ok", ST_BREACH: "breach", ST_REST: "rest", ST_SMALL_STEP: "step too small",
                ST_NONFINITE: "non-finite state", ST_MAX_STEPS: "too many steps", ST_TAIL: "ok (linear tail)"}
#: exact hold: largest sample interval (s) and samples per 1/||A||
HOLD_MAX_DT, HOLD_DT_NORM = 0.05, 8.0
#: tail: try the linearised tail every this many accepted steps once the state is quiet
TAIL_EVERY = 32
#: the tail's linear model is propagated in samples until its derivative has decayed below this fraction of
#: the derivative at the switch, then jumps to t_end exactly; the model's derivative is checked against the
#: true one there (relative error allowed, of |f0|)
TAIL_DECAY, TAIL_CHECK, TAIL_MAX_SAMPLES = 1e-6, 1e-3, 20000


class Settings(NamedTuple):
    """One run's integrator and monitor settings (times in s; tolerances in scipy's meaning)."""

    method: int  # M_*
    rtol: float
    atol: float
    dt: float  # rk4 step / zoh sample period
    t_end: float
    max_step: float
    max_steps: int
    target: float  # band settling of state ``track`` (-1: none) around ``target`` within ``band``
    band: float
    track: int
    stop_limit: float  # any state of stop_idx above this ends the run (ST_BREACH)
    autonomous: bool  # no t in the plant's derivatives (exact rest, hold and tail need it)
    exact_hold: bool
    tail: bool
    tail_quiet: float  # |dx/dt| below which the linearised tail is tried (state units per s)


class Controller(NamedTuple):
    """The FIS controller block of one thread: u = clip(FIS(y[in_idx]) scattered to out_idx, u_lo, u_hi),
    plant inputs no output drives take u_def. xin, yout, work are that thread's scratch buffers."""

    fis: FastFis
    ip: np.ndarray  # (Mi, 4) input MF parameters
    op: np.ndarray  # (Mo, K) output MF parameters
    cons: np.ndarray  # (R, n_out) rule consequents
    in_idx: np.ndarray  # (n_in,) int64 state read by each FIS input
    out_idx: np.ndarray  # (n_out,) int64 plant input driven by each FIS output (-1: unused)
    u_lo: np.ndarray  # (n_u,)
    u_hi: np.ndarray  # (n_u,)
    u_def: np.ndarray  # (n_u,)
    xin: np.ndarray  # (n_in,)
    yout: np.ndarray  # (n_out,)
    work: np.ndarray  # (fis.ints[WORK],)


class Batch(NamedTuple):
    """The inputs of a batch of P simulations: the FIS structure, per-individual rows (first axis P) and the
    wiring shared by all."""

    fis: FastFis
    ip: np.ndarray  # (P, Mi, 4)
    op: np.ndarray  # (P, Mo, K)
    cons: np.ndarray  # (P, R, n_out) int64
    pp: np.ndarray  # (P, n_p) plant params
    x0: np.ndarray  # (P, n) initial states
    amat: np.ndarray  # (P, n, n) state matrices for the exact hold (zeros without it)
    in_idx: np.ndarray  # (n_in,) int64
    out_idx: np.ndarray  # (n_out,) int64
    u_lo: np.ndarray  # (n_u,)
    u_hi: np.ndarray  # (n_u,)
    u_def: np.ndarray  # (n_u,)
    stop_idx: np.ndarray  # (k,) int64


class Outputs(NamedTuple):
    """What a batch fills, per individual p: res[p] (R_N,) by the R_* layout, x_max, x_final (n,), effort
    (n_u,), up to rec.shape[1] rows (t, x, u) of rec[p] and their count nrec[p]."""

    res: np.ndarray  # (P, R_N)
    ymax: np.ndarray  # (P, n)
    yfin: np.ndarray  # (P, n)
    effort: np.ndarray  # (P, n_u)
    rec: np.ndarray  # (P, T, 1 + n + n_u)
    nrec: np.ndarray  # (P,) int64
