"""Stability of the sampled F-4 loop with a fixed PID: the closed-loop spectral radius (exact without actuator
limits), used by the ``pid_ga`` cost and the degradation sweep."""

from __future__ import annotations

import numpy as np

from gfstool.cases.f4.model import F4Case
from gfstool.controllers.pid import PidConfig, as_ps


def closed_loop_radius(case: F4Case, kp, ki, kd, cfg: PidConfig) -> np.ndarray:
    """Spectral radius ``(P, S)`` of the sampled linear loop with a fixed PID (no limits): > 1 is unstable.

    Augmented state ``[x, e_int, e_prev, e_der]``; exact for ``anti_windup`` without active limits.
    """
    pl = case.plant
    S, n = pl.n_conditions, pl.n_states
    P = np.shape(np.asarray(kp))[0] if np.ndim(kp) else 1
    kp, ki, kd = (as_ps(g, (P, S)) for g in (kp, ki, kd))
    dt = cfg.dt
    # e = -C x (the reference only shifts the fixed point). Derivative: e_der' = a e_der + b (e - e_prev).
    a, b = (0.0, 1.0 / dt) if cfg.n_filter is None else (1 / (1 + cfg.n_filter * dt), cfg.n_filter / (1 + cfg.n_filter * dt))
    m = n + 3
    M = np.zeros((P, S, m, m))
    C = pl.Cd[None]  # (1, S, n)
    # u = kp e + ki (ei + dt e) + kd (a ed + b (e - ep)), e = -C x
    gx = -(kp + ki * dt + kd * b)[..., None] * C  # (P, S, n)
    gi, gp, gd = ki, -kd * b, kd * a
    B = pl.Bd[None]
    M[..., :n, :n] = pl.Ad[None] + B[..., :, None] * gx[..., None, :]
    M[..., :n, n] = B * gi[..., None]
    M[..., :n, n + 1] = B * gp[..., None]
    M[..., :n, n + 2] = B * gd[..., None]
    M[..., n, :n] = -dt * C
    M[..., n, n] = 1.0
    M[..., n + 1, :n] = -C
    M[..., n + 2, :n] = -b * C
    M[..., n + 2, n + 1] = -b
    M[..., n + 2, n + 2] = a
    return np.abs(np.linalg.eigvals(M)).max(axis=-1)



__all__ = ["closed_loop_radius"]
