"""Membership functions in the FIS kernel: the dispatch from a registry MF code to its numba function (``mf_mu``
the five classic types, ``mf_any`` every type), the Tsukamoto inverses and the terms' centres."""

from __future__ import annotations

import math

from gfstool.fis import mf_linear as L
from gfstool.fis import mf_smooth as S
from gfstool.fis._jit import jit as _jit
from gfstool.fis._jit import jit_inline as _jit_in
from gfstool.fis.membership import GAUSS, GBELL, SIGMOID, TRAP, TRI
from gfstool.fis.mf_linear import trap_mu
from gfstool.fis.registry import CODES


(GAUSS2, DSIGMOID, PSIGMOID, PISHAPE, SSHAPE, ZSHAPE, RAMP, CONCAVE, COSINE, DISCRETE, RECTANGLE, SPIKE, BINARY,
 SIGDIFF) = (CODES[k] for k in ("gauss2", "dsigmoid", "psigmoid", "pishape", "sshape", "zshape", "ramp", "concave",
                                "cosine", "discrete", "rectangle", "spike", "binary", "sigdiff"))


@_jit_in
def mf_mu(kind, prm, j, x):
    """Membership of MF ``j`` (parameter row ``prm[j]``) at ``x``. Rows are indexed, not sliced: array views
    in a hot loop cost reference counting."""
    if kind == TRI:
        return trap_mu(x, prm[j, 0], prm[j, 1], prm[j, 1], prm[j, 2])
    if kind == TRAP:
        return trap_mu(x, prm[j, 0], prm[j, 1], prm[j, 2], prm[j, 3])
    if kind == GAUSS:
        z = (x - prm[j, 1]) / prm[j, 0]
        return math.exp(-0.5 * z * z)
    if kind == GBELL:
        return 1.0 / (1.0 + abs((x - prm[j, 2]) / prm[j, 0]) ** (2.0 * prm[j, 1]))
    if kind == SIGMOID:
        return 1.0 / (1.0 + math.exp(-prm[j, 0] * (x - prm[j, 1])))
    return math.nan


@_jit
def mf_any(kind, prm, j, x):
    """Membership of MF ``j`` of any registry type. ``mf_mu`` stays the five classic types: kept small,
    numba/LLVM inline it into the grid loops (with every type in one function the grid kernel ran 2.5x
    slower, bench/bench_fis.py)."""
    if kind <= SIGMOID:
        return mf_mu(kind, prm, j, x)
    return _mf_more(kind, prm, j, x)


@_jit
def _mf_more(kind, prm, j, x):
    """The registry's further MF types (kept out of ``mf_mu`` so that the five types every case study uses
    stay a short branch chain). One line per type: its code and its ``nb_`` function."""
    if kind == RAMP:
        return L.nb_ramp(prm, j, x)
    if kind == SSHAPE:
        return S.nb_sshape(prm, j, x)
    if kind == ZSHAPE:
        return S.nb_zshape(prm, j, x)
    if kind == PISHAPE:
        return S.nb_pishape(prm, j, x)
    if kind == GAUSS2:
        return S.nb_gauss2(prm, j, x)
    if kind == DSIGMOID:
        return S.nb_dsigmoid(prm, j, x)
    if kind == PSIGMOID:
        return S.nb_psigmoid(prm, j, x)
    if kind == SIGDIFF:
        return S.nb_sigdiff(prm, j, x)
    if kind == CONCAVE:
        return S.nb_concave(prm, j, x)
    if kind == COSINE:
        return S.nb_cosine(prm, j, x)
    if kind == SPIKE:
        return S.nb_spike(prm, j, x)
    if kind == RECTANGLE:
        return L.nb_rectangle(prm, j, x)
    if kind == BINARY:
        return L.nb_binary(prm, j, x)
    if kind == DISCRETE:
        return L.nb_discrete(prm, j, x)
    return math.nan


@_jit
def _tsukamoto(kind, prm, j, y):
    """x at which monotonic MF ``j`` reaches y (registry ``tsukamoto``)."""
    if kind == RAMP:
        return S.nbts_ramp(prm, j, y)
    if kind == SIGMOID:
        return S.nbts_sigmoid(prm, j, y)
    if kind == SSHAPE:
        return S.nbts_sshape(prm, j, y)
    if kind == ZSHAPE:
        return S.nbts_zshape(prm, j, y)
    if kind == CONCAVE:
        return S.nbts_concave(prm, j, y)
    return math.nan


@_jit_in
def _centre(kind, prm, j):
    if kind == TRI:
        return prm[j, 1]
    if kind == TRAP:
        return 0.5 * (prm[j, 1] + prm[j, 2])
    if kind == GAUSS:
        return prm[j, 1]
    if kind == GBELL:
        return prm[j, 2]
    if kind == SIGMOID:
        return prm[j, 1]
    if kind == GAUSS2 or kind == DSIGMOID or kind == PSIGMOID:
        return 0.5 * (prm[j, 1] + prm[j, 3])
    if kind == PISHAPE:
        return 0.5 * (prm[j, 1] + prm[j, 2])
    if kind == SSHAPE or kind == ZSHAPE or kind == RAMP or kind == RECTANGLE:
        return 0.5 * (prm[j, 0] + prm[j, 1])
    if kind == CONCAVE:
        return prm[j, 1]
    if kind == SIGDIFF:
        return 0.5 * (prm[j, 0] + prm[j, 3])
    return prm[j, 0]  # cosine, spike, binary
