"""The controller block and the closed-loop derivative, as called inside every Runge-Kutta stage.

``rhs`` is the plant's compiled right-hand side ``rhs(t, x (n,), u (n_u,), p (n_p,), dx (n,)) -> 0`` passed as
a first-class function (a numba ``cfunc``, see ``gfstool.plants.ode``), so that one compiled integrator serves
every plant.
"""

from __future__ import annotations

import numba as nb

from gfstool.fis.fast import fis_eval

#: every kernel of the closed loop: numpy's float error model (see gfstool.fis.fast); not cached on their own:
#: the generated batch kernel that calls them is (``gfstool.sim.kernel``), with their code linked in. Called
#: from compiled code only, so numba builds neither the Python nor the C wrapper of each (unboxing a Controller
#: and a Tableau: about a tenth of the cold compile, docs/benchmarks.md "Cold compile")
jit = nb.njit(error_model="numpy", no_cpython_wrapper=True, no_cfunc_wrapper=True)
#: inlined where called: the controller and the closed-loop derivative run in every stage (inlined, numba can
#: drop the reference counting of the controller's arrays and pass nothing by value)
jit_inline = nb.njit(error_model="numpy", inline="always")


@jit_inline
def control(ctl, y, u):
    """u (n_u,) = saturate(FIS(y[in_idx])) scattered to the plant inputs out_idx (others take u_def)."""
    s, ip, op, cons, in_idx, out_idx, u_lo, u_hi, u_def, xin, yout, work = ctl
    for i in range(in_idx.shape[0]):
        xin[i] = y[in_idx[i]]
    fis_eval(s, ip, op, cons, xin, yout, work)
    for j in range(u.shape[0]):
        u[j] = u_def[j]
    for o in range(out_idx.shape[0]):
        if out_idx[o] >= 0:
            u[out_idx[o]] = yout[o]
    for j in range(u.shape[0]):
        u[j] = min(max(u[j], u_lo[j]), u_hi[j])


@jit_inline
def closed_loop(rhs, ctl, pp, t, y, dy, u):
    """Closed-loop derivative dy (n,) at (t, y) with the controller live; u (n_u,) receives the input used."""
    control(ctl, y, u)
    rhs(t, y, u, pp, dy)


@jit_inline
def derivative(rhs, ctl, pp, t, y, dy, u, hold, uh):
    """Closed-loop derivative dy at (t, y); u receives the input used: the held uh when ``hold`` (zoh), else
    the controller's. (Callers that never hold call ``closed_loop``: a constant ``hold`` argument would be a
    second compiled specialisation.)"""
    if hold:
        for j in range(u.shape[0]):
            u[j] = uh[j]
        rhs(t, y, u, pp, dy)
    else:
        closed_loop(rhs, ctl, pp, t, y, dy, u)
