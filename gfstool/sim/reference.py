"""The plain numpy/scipy closed loop that the numba kernels are tested against (and the path for ``python``
plants). One individual at a time: ``scipy.integrate.solve_ivp`` (DOP853 or RK45) with the numpy FIS
(``gfstool.fis.evaluate``) inside the right-hand side, or plain Python loops for ``rk4`` and ``zoh``.

Monitors are computed after the run from the solver's own dense output: the last band crossing by
``brentq``, interior maxima by bounded scalar minimisation, the effort by 5-point Gauss-Legendre quadrature
of |u| on every step. Slow (a 500 s cart run takes tens of seconds); that is the point of the fast path.
"""

from __future__ import annotations

import numpy as np
from scipy.integrate import solve_ivp
from scipy.interpolate import CubicHermiteSpline
from scipy.optimize import brentq, minimize_scalar

from gfstool.fis.compiled import CompiledFis, FisParams
from gfstool.fis.evaluate import evaluate
from gfstool.plants.ode import CompiledPlant
from gfstool.sim import kernel as kn
from gfstool.sim.closed_loop import LoopResult, Monitor, SimSpec, Wiring

_GL_X, _GL_W = np.polynomial.legendre.leggauss(5)


def _controller(fis: CompiledFis, params: FisParams, plant: CompiledPlant, wiring: Wiring):
    def u_of(Y: np.ndarray) -> np.ndarray:
        """Y (N, n) -> U (N, n_u), saturated."""
        y = evaluate(fis, params, Y[:, wiring.in_idx][None])[0]  # (N, n_out)
        U = np.broadcast_to(wiring.u_default, (Y.shape[0], plant.n_inputs)).copy()
        for o, j in enumerate(wiring.out_idx):
            if j >= 0:
                U[:, j] = y[:, o]
        return np.clip(U, plant.u_lo, plant.u_hi)
    return u_of


def _one(fis, params, plant, sim, wiring, monitor, pp, x0, record):
    t_end = sim.horizon(plant)
    u_of = _controller(fis, params, plant, wiring)
    n = plant.n_states

    def f_u(t, y, u):
        return plant.rhs_numpy(t, y[None], u[None], pp)[0]

    nfev = 0
    if sim.method in ("dop853", "rk45"):
        def rhs(t, y):
            return f_u(t, y, u_of(y[None])[0])
        sol = solve_ivp(rhs, (0.0, t_end), x0, method=sim.method.upper() if sim.method == "rk45" else "DOP853",
                        rtol=sim.rtol, atol=sim.atol, max_step=sim.max_step, dense_output=True)
        if sol.status != 0:
            status = kn.ST_NONFINITE if not np.all(np.isfinite(sol.y)) else kn.ST_SMALL_STEP
        else:
            status = kn.ST_OK
        ts, Y = sol.t, sol.y.T
        dense = sol.sol
        nfev = sol.nfev
        dY = np.array([rhs(t, y) for t, y in zip(ts, Y)])
    else:
        ts_l, Y_l, dY_l = [0.0], [np.array(x0, float)], []
        t, y = 0.0, np.array(x0, float)
        status = kn.ST_OK
        dt = sim.dt
        k = 0
        while t < t_end - 1e-12 * t_end:
            h = min(dt, t_end - t)
            if sim.method == "rk4":
                def rhs(tt, yy):
                    return f_u(tt, yy, u_of(yy[None])[0])
                k1 = rhs(t, y)
                k2 = rhs(t + h / 2, y + h / 2 * k1)
                k3 = rhs(t + h / 2, y + h / 2 * k2)
                k4 = rhs(t + h, y + h * k3)
                y = y + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
                nfev += 4
            else:  # zoh: hold the sampled input, integrate the plant exactly enough
                u = u_of(y[None])[0]
                seg = solve_ivp(lambda tt, yy: f_u(tt, yy, u), (t, t + h), y, method="DOP853",
                                rtol=sim.rtol, atol=sim.atol)
                y = seg.y[:, -1]
                nfev += seg.nfev
            k += 1
            t = k * dt if k * dt < t_end else t_end
            ts_l.append(t)
            Y_l.append(y.copy())
            if not np.all(np.isfinite(y)):
                status = kn.ST_NONFINITE
                break
        ts, Y = np.array(ts_l), np.array(Y_l)
        U_pts = u_of(Y)
        dY = np.array([f_u(tt, yy, uu) for tt, yy, uu in zip(ts, Y, U_pts)])
        dense = CubicHermiteSpline(ts, Y, dY, axis=0) if len(ts) > 1 else None

    def at(t):
        return dense(t) if sim.method in ("dop853", "rk45") else dense(t)

    # band settling: last time outside
    t_out = 0.0
    if monitor.track >= 0:
        out = np.abs(monitor.target - Y[:, monitor.track]) > monitor.band
        if out[-1]:
            t_out = t_end
        elif out.any():
            i = int(np.nonzero(out)[0][-1])
            g = lambda s: abs(monitor.target - at(s)[monitor.track]) - monitor.band  # noqa: E731
            t_out = brentq(g, ts[i], ts[i + 1], xtol=1e-14, rtol=1e-15)
    # maxima: step points, refined where a derivative changes sign from + to -
    x_max = Y.max(axis=0)
    for i in range(n):
        for k in np.nonzero((dY[:-1, i] > 0) & (dY[1:, i] < 0))[0]:
            r = minimize_scalar(lambda s: -at(s)[i], bounds=(ts[k], ts[k + 1]), method="bounded",
                                options={"xatol": 1e-12 * max(1.0, ts[k + 1])})
            x_max[i] = max(x_max[i], -r.fun)
    # effort: integral of |u| (Gauss-Legendre on every step; zoh: the held input exactly)
    h = np.diff(ts)
    if sim.method == "zoh":
        effort = (np.abs(u_of(Y[:-1])) * h[:, None]).sum(axis=0)
    else:
        tq = (ts[:-1, None] + 0.5 * h[:, None] * (1 + _GL_X[None])).ravel()
        Uq = np.abs(u_of(np.atleast_2d(at(tq)).T if sim.method in ("dop853", "rk45") else at(tq)))
        effort = (Uq.reshape(len(h), 5, -1) * (0.5 * h[:, None, None] * _GL_W[None, :, None])).sum(axis=(0, 1))
    if status == kn.ST_OK and monitor.stop_idx and np.max(x_max[list(monitor.stop_idx)]) > monitor.stop_limit:
        status = kn.ST_BREACH
    traj = np.column_stack([ts, Y, u_of(Y)]) if record else None
    return status, ts[-1], t_out, nfev, len(ts) - 1, Y[-1], x_max, effort, traj


def simulate_reference(fis: CompiledFis, params: FisParams, plant: CompiledPlant, sim: SimSpec, wiring: Wiring,
                       monitor: Monitor = Monitor(), *, plant_params: np.ndarray | None = None,
                       x0: np.ndarray | None = None, record: bool = False) -> LoopResult:
    """Like ``gfstool.sim.closed_loop.simulate``, with scipy and the numpy FIS. A breach does not stop the run
    here (the status says so); ``record`` keeps every step point (t, x, u)."""
    P = params.size
    rows = []
    for p in range(P):
        sub = FisParams(params.in_params[p:p + 1], params.out_params[p:p + 1], params.cons[p:p + 1])
        pp = plant.params if plant_params is None else np.broadcast_to(plant_params, (P, len(plant.params)))[p]
        xp = plant.x0 if x0 is None else np.broadcast_to(x0, (P, plant.n_states))[p]
        rows.append(_one(fis, sub, plant, sim, wiring, monitor, np.asarray(pp, float), np.asarray(xp, float),
                         record))
    col = list(zip(*rows))
    return LoopResult(
        status=np.array(col[0], dtype=np.int64), t_stop=np.array(col[1]), t_out=np.array(col[2]),
        nfev=np.array(col[3], dtype=np.int64), nstep=np.array(col[4], dtype=np.int64),
        nrej=np.zeros(P, dtype=np.int64), x_final=np.array(col[5]), x_max=np.array(col[6]),
        effort=np.array(col[7]), t_end=sim.horizon(plant), trajectories=list(col[8]) if record else [],
    )


__all__ = ["simulate_reference"]
