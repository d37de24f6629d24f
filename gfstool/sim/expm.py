"""The matrix-exponential step shared by the exact hold and the linear tail.

Both solve an affine system x' = M x + f0 from a point, written as the augmented generator
``Mu = [[M, f0], [0, 0]]`` ((n+1, n+1), per unit time) acting on z = [x - x(0), 1]: z(s) = exp(s Mu) z(0).
``affine_start`` sets that up for a sample interval, ``propagate`` takes a sample, ``affine`` is the model's
derivative f0 + M z; ``gfstool.sim.ode_exact`` uses ``expm`` and ``affine`` too.
"""

from __future__ import annotations

import numba as nb
import numpy as np

#: the closed loop's decorator, but callable from Python too (the tests check these against scipy)
jit = nb.njit(error_model="numpy")


@jit
def inf_norm(M):
    """max_i sum_j |M[i, j]| of a square matrix."""
    m = M.shape[0]
    nrm = 0.0
    for i in range(m):
        r = 0.0
        for j in range(m):
            r += abs(M[i, j])
        nrm = max(nrm, r)
    return nrm


@jit
def augmented(M, f0):
    """[[M, f0], [0, 0]] (n+1, n+1)."""
    n = M.shape[0]
    Mu = np.zeros((n + 1, n + 1))
    for i in range(n):
        for j in range(n):
            Mu[i, j] = M[i, j]
        Mu[i, n] = f0[i]
    return Mu


@jit
def expm(Mu, s):
    """exp(s Mu) of a small square matrix: scaling and squaring with a degree-18 Taylor polynomial
    (||s Mu / 2^q||_inf <= 0.5: truncation below 1e-22 relative)."""
    m = Mu.shape[0]
    M = np.empty((m, m))
    for i in range(m):
        for j in range(m):
            M[i, j] = Mu[i, j] * s
    nrm = inf_norm(M)
    sq = 0
    while nrm > 0.5:
        nrm *= 0.5
        sq += 1
    scale = 0.5 ** sq
    for i in range(m):
        for j in range(m):
            M[i, j] = M[i, j] * scale
    X = np.eye(m)
    T = np.empty((m, m))
    for k in range(18, 0, -1):
        for i in range(m):
            for j in range(m):
                acc = 0.0
                for q in range(m):
                    acc += M[i, q] * X[q, j]
                T[i, j] = acc / k
        for i in range(m):
            for j in range(m):
                X[i, j] = T[i, j] + (1.0 if i == j else 0.0)
    for _ in range(sq):
        for i in range(m):
            for j in range(m):
                acc = 0.0
                for q in range(m):
                    acc += X[i, q] * X[q, j]
                T[i, j] = acc
        for i in range(m):
            for j in range(m):
                X[i, j] = T[i, j]
    return X


@jit
def affine_start(M, f0, dt):
    """The exact solution of x' = M x + f0 (M (n, n)) from a point, for samples of dt: (Mu, E = exp(dt Mu),
    z = [0, ..., 0, 1] (n+1,) the state at the point, zn (n+1,) zeros for the next sample)."""
    n = M.shape[0]
    Mu = augmented(M, f0)
    E = expm(Mu, dt)
    z = np.zeros(n + 1)
    z[n] = 1.0
    zn = np.zeros(n + 1)
    return Mu, E, z, zn


@jit
def affine(M, z, v, out):
    """out = v + M z (M (m, k), the first k entries of z; v and out (m,)), summed from v[i] in column order."""
    for i in range(M.shape[0]):
        acc = v[i]
        for j in range(M.shape[1]):
            acc += M[i, j] * z[j]
        out[i] = acc


@jit
def propagate(E, z, zn):
    """zn = E z (one step of a precomputed exponential)."""
    m = z.shape[0]
    for i in range(m):
        acc = 0.0
        for j in range(m):
            acc += E[i, j] * z[j]
        zn[i] = acc


@jit
def expm_step(Mu, s, z, zn):
    """zn = exp(s Mu) z: the exact solution s later."""
    propagate(expm(Mu, s), z, zn)
