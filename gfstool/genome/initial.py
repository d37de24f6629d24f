"""Genes of the source FIS itself (``initial: true``): the seed of generation 0.

Free points and rule consequents are read off the FIS. Named genes are fitted: a bounded least-squares
fit of the templated points to the FIS's own points, each residual divided by its universe width. A
template that changes a term's shape compares like with like (tri ``a b c`` as trap ``a b b c``; trap
``a b c d`` as tri ``a (b+c)/2 d``; other changes are left out of the fit). When the FIS is expressible
(the cart's positions and velocities) the fit is exact; otherwise it is the nearest genome in the gene box
(the cart's force tri [-2, -1, 0] is the trap [-2, -1-oTrap, -1+oTrap, 0] only at oTrap = 0 < 0.05).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
from scipy.optimize import least_squares

from gfstool.expr import Expr
from gfstool.genome.repair import repair_params

if TYPE_CHECKING:  # pragma: no cover
    from gfstool.genome.template import Genome, _Slot


def _target(slot: "_Slot", kind: str, params: list[float]) -> np.ndarray | None:
    """The source term's parameters in the slot's shape, or None if the shapes do not compare."""
    p = list(params)
    if kind == slot.kind:
        return np.array(p)
    if kind == "tri" and slot.kind == "trap":
        return np.array([p[0], p[1], p[1], p[2]])
    if kind == "trap" and slot.kind == "tri":
        return np.array([p[0], 0.5 * (p[1] + p[2]), p[3]])
    return None


def derive_initial(genome: "Genome") -> tuple[np.ndarray, float]:
    """(x (G,), fit error): the genes of the source FIS, and the largest remaining difference of a
    templated point from the FIS's own, as a fraction of its universe width (0 when exact)."""
    sp = genome.space
    x = 0.5 * (sp.lower + sp.upper)
    fis = genome.source
    # free genes
    for slot in genome.slots:
        if slot.sources and all(isinstance(s, int) for s in slot.sources):
            var = (fis.inputs if slot.side == "in" else fis.outputs)[slot.var]
            x[list(slot.sources)] = var.terms[slot.term].params
    # rule genes
    for col, (r, j) in zip(genome.rule_cols, genome.rule_cells):
        c = int(genome.compiled.cons[r, j])
        x[col] = c if c >= 0 else (len(fis.outputs[j].terms) - 1) // 2
    # scaling factors: the unscaled FIS
    for col in genome.scale_cols.values():
        x[col] = 1.0
    x = np.clip(x, sp.lower, sp.upper)

    # named genes: least squares against the templated terms
    fitted = []
    for slot in genome.slots:
        if any(isinstance(s, int) for s in slot.sources):
            continue
        var = (fis.inputs if slot.side == "in" else fis.outputs)[slot.var]
        t = _target(slot, var.terms[slot.term].type, var.terms[slot.term].params)
        if t is not None:
            fitted.append((slot, t, slot.hi - slot.lo))
    named_cols = np.array(list(genome.named.values()), dtype=np.int64)
    free_cols = named_cols[sp.lower[named_cols] < sp.upper[named_cols]] if named_cols.size else named_cols

    def residuals(Z: np.ndarray) -> np.ndarray:
        """(k, n_free) candidate named genes -> (k, n_residuals), one vectorized decode for all k."""
        X = np.repeat(x[None], Z.shape[0], axis=0)
        X[:, free_cols] = Z
        env = genome._env(X)
        return np.concatenate([(genome._slot_raw(slot, X, env) - t) / w for slot, t, w in fitted], axis=1)

    if fitted and free_cols.size and any(isinstance(s, Expr) for slot, _, _ in fitted for s in slot.sources):
        lo, hi = sp.lower[free_cols], sp.upper[free_cols]
        step = 1e-7 * (hi - lo)

        def residual(z: np.ndarray) -> np.ndarray:
            return residuals(z[None])[0]

        def jacobian(z: np.ndarray) -> np.ndarray:  # forward differences, stepping inwards at a bound
            h = np.where(z + step <= hi, step, -step)
            Z = np.vstack([z, z + np.diag(h)])
            R = residuals(Z)
            return ((R[1:] - R[0]) / h[:, None]).T

        res = least_squares(residual, x[free_cols], jac=jacobian, bounds=(lo, hi),
                            method="trf", xtol=1e-15, ftol=1e-15, gtol=1e-15)
        z = np.clip(res.x, sp.lower[free_cols], sp.upper[free_cols])
        # trf approaches an active bound only asymptotically: snap genes within 1e-6 of a bound onto it
        # when that does not make the fit worse
        best = float(np.sum(residual(z) ** 2))
        for k in range(z.size):
            for b in (lo[k], hi[k]):
                if 0 < abs(z[k] - b) <= 1e-6 * (hi[k] - lo[k]):
                    trial = z.copy()
                    trial[k] = b
                    cost = float(np.sum(residual(trial) ** 2))
                    if cost <= best:
                        z, best = trial, cost
        x[free_cols] = z

    x = genome.repair(x[None])[0]
    err = 0.0
    X = x[None]
    env = genome._env(X)
    for slot, t, w in fitted:
        v = repair_params(slot.kind, genome._slot_raw(slot, X, env), slot.lo, slot.hi)[0]
        err = max(err, float(np.max(np.abs(v - t)) / w))
    return x, err


__all__ = ["derive_initial"]
