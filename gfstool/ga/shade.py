"""SHADE: success-history based adaptive differential evolution (Tanabe & Fukunaga, CEC 2013).

Generation 0 is ``NP`` genomes (the seeds first, then uniform random). Each next generation::

    for each target i (one batch of NP trials):
        r  <- uniform on 0..H-1;  CR_i <- clip(N(M_CR[r], 0.1), 0, 1)
        F_i <- Cauchy(M_F[r], 0.1), redrawn while <= 0, cut to 1
        pbest <- one of the ceil(p NP) best (Deb's rules); r1 <- population != i; r2 <- population U archive,
                 != i, r1
        v <- x_i + F_i (x_pbest - x_i) + F_i (x_r1 - x_r2)          # current-to-pbest/1
        a gene past a bound goes half-way from x_i to that bound      # the paper's repair
        u <- binomial crossover of x_i and v (rate CR_i, one gene j_rand always from v); integer genes rounded
    selection: u_i replaces x_i unless x_i beats it (Deb's rules); a strictly better u_i sends x_i to the
               archive (a random member leaves when it is full) and records (F_i, CR_i, improvement)
    memory: M_CR[k], M_F[k] <- weighted mean / weighted Lehmer mean of the successful values (weights: the
            improvements), k <- (k + 1) mod H, only when something succeeded

The improvement is the violation's decrease when the two differ in violation, else the cost's; a failed
target (+inf) gives weight to the successes that replaced failures only. Fixed genes never move.
"""

from __future__ import annotations

import math
from typing import Any, Mapping

import numpy as np

from gfstool.ga import constraints as cons
from gfstool.ga.batch import BatchOptimizer, fits as _fits


class Shade(BatchOptimizer):
    """SHADE over the gene space (``ga.shade`` settings)."""

    name = "shade"

    def _start(self, initial: np.ndarray | None) -> None:
        s = self.spec.shade
        self._np = s.population if s.population is not None else self.spec.population
        X = self.space.sample(self._rng, self._np)
        if initial is not None:
            X[: initial.shape[0]] = _fits(initial, self._np)
        self._pop = X
        self._pop_cost = np.full(self._np, np.nan)
        self._pop_viol = np.zeros(self._np)
        self._archive = np.empty((0, self.space.size))
        self._m_cr = np.full(s.memory, 0.5)
        self._m_f = np.full(s.memory, 0.5)
        self._k = 0
        self._trial_f = np.zeros(0)
        self._trial_cr = np.zeros(0)
        self._initialized = False

    def _propose(self) -> np.ndarray:
        if not self._initialized:
            return self._pop.copy()
        return self._trials()

    def _trials(self) -> np.ndarray:
        rng, n, s = self._rng, self._np, self.spec.shade
        r = rng.integers(0, s.memory, size=n)
        cr = np.clip(rng.normal(self._m_cr[r], 0.1), 0.0, 1.0)
        f = np.empty(n)
        for i in range(n):
            fi = 0.0
            while fi <= 0.0:
                fi = self._m_f[r[i]] + 0.1 * math.tan(math.pi * (rng.random() - 0.5))
            f[i] = min(fi, 1.0)
        kv = self._key(self._pop_viol)
        order = cons.order(self._pop_cost, kv, self._mode)
        n_best = max(1, int(math.ceil(s.p_best * n)))
        pbest = order[rng.integers(0, n_best, size=n)]
        union = np.concatenate([self._pop, self._archive])
        r1 = np.empty(n, dtype=np.int64)
        r2 = np.empty(n, dtype=np.int64)
        for i in range(n):
            r1[i] = _draw_other(rng, n, (i,))
            r2[i] = _draw_other(rng, union.shape[0], (i, int(r1[i])))
        X = self._pop
        V = X + f[:, None] * (X[pbest] - X) + f[:, None] * (X[r1] - union[r2])
        V = np.where(V < self._lo, (self._lo + X) / 2.0, V)
        V = np.where(V > self._hi, (self._hi + X) / 2.0, V)
        cross = rng.random(X.shape) < cr[:, None]
        cross[np.arange(n), rng.integers(0, self.space.size, size=n)] = True
        U = np.where(cross & self._free, V, X)
        self._trial_f, self._trial_cr = f, cr
        return self._bounded(U)

    def _observe(self, X: np.ndarray, cost: np.ndarray, key_viol: np.ndarray, viol: np.ndarray) -> None:
        m = X.shape[0]
        if not self._initialized:
            self._pop[:m], self._pop_cost[:m], self._pop_viol[:m] = X, cost, viol
            self._initialized = True
            return
        kv_pop = self._key(self._pop_viol)
        wins, deltas = [], []
        for i in range(m):
            ct, vt, cp, vp = float(cost[i]), float(key_viol[i]), float(self._pop_cost[i]), float(kv_pop[i])
            if cons.better(cp, vp, ct, vt):
                continue  # the target beats the trial
            if cons.better(ct, vt, cp, vp):
                wins.append(i)
                deltas.append(vp - vt if vp != vt else cp - ct)
                self._to_archive(self._pop[i])
            self._pop[i], self._pop_cost[i], self._pop_viol[i] = X[i], cost[i], viol[i]
        if wins:
            self._update_memory(np.array(wins), np.array(deltas, dtype=float))

    def _to_archive(self, x: np.ndarray) -> None:
        cap = int(round(self.spec.shade.archive * self._np))
        if cap <= 0:
            return
        if self._archive.shape[0] >= cap:
            self._archive[self._rng.integers(0, self._archive.shape[0])] = x
        else:
            self._archive = np.concatenate([self._archive, x[None, :]])

    def _update_memory(self, wins: np.ndarray, delta: np.ndarray) -> None:
        inf = np.isinf(delta)
        w = inf.astype(float) if inf.any() else delta
        w = w / w.sum() if w.sum() > 0 else np.full(w.size, 1.0 / w.size)
        sf, scr = self._trial_f[wins], self._trial_cr[wins]
        self._m_cr[self._k] = float((w * scr).sum())
        self._m_f[self._k] = float((w * sf**2).sum() / (w * sf).sum())
        self._k = (self._k + 1) % self._m_cr.size

    def _generation(self) -> tuple[np.ndarray, np.ndarray]:
        return self._pop_cost, self._pop_viol

    def _algo_state(self) -> dict[str, Any]:
        return {"np": self._np, "pop": self._pop.copy(), "pop_cost": self._pop_cost.copy(),
                "pop_viol": self._pop_viol.copy(), "archive": self._archive.copy(), "m_cr": self._m_cr.copy(),
                "m_f": self._m_f.copy(), "k": self._k, "trial_f": self._trial_f.copy(),
                "trial_cr": self._trial_cr.copy(), "initialized": self._initialized}

    def _load_algo(self, d: Mapping[str, Any]) -> None:
        G = self.space.size
        self._np = int(d["np"])
        self._pop = np.array(d["pop"], dtype=float).reshape(-1, G)
        self._pop_cost = np.array(d["pop_cost"], dtype=float).reshape(-1)
        self._pop_viol = np.array(d["pop_viol"], dtype=float).reshape(-1)
        self._archive = np.array(d["archive"], dtype=float).reshape(-1, G)
        self._m_cr = np.array(d["m_cr"], dtype=float).reshape(-1)
        self._m_f = np.array(d["m_f"], dtype=float).reshape(-1)
        self._k = int(d["k"])
        self._trial_f = np.array(d["trial_f"], dtype=float).reshape(-1)
        self._trial_cr = np.array(d["trial_cr"], dtype=float).reshape(-1)
        self._initialized = bool(d["initialized"])


def _draw_other(rng: np.random.Generator, n: int, exclude: tuple[int, ...]) -> int:
    """Uniform on 0..n-1 without the indices in ``exclude`` (all of 0..n-1 if nothing else is left)."""
    allowed = n - len(set(e for e in exclude if 0 <= e < n))
    if allowed <= 0:
        return int(rng.integers(0, n))
    j = int(rng.integers(0, allowed))
    for e in sorted(set(e for e in exclude if 0 <= e < n)):
        if j >= e:
            j += 1
    return j
