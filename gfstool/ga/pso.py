"""Particle swarm optimization with the constriction-equivalent inertia (Clerc & Kennedy 2002; Bratton &
Kennedy 2007's standard PSO), the bests under Deb's rules.

Generation 0 is the swarm's first positions (the seeds first, then uniform random), velocities
``U[-vmax, vmax] / 2`` per gene, ``vmax = pso.vmax * (upper - lower)``. Each next generation::

    g_i  <- the best personal best of i's neighbourhood (the whole swarm, or i-1, i, i+1 on a ring)
    v_i  <- w v_i + c1 r1 (p_i - x_i) + c2 r2 (g_i - x_i)       r1, r2 ~ U[0, 1) per gene
    v_i  <- clip(v_i, -vmax, vmax)
    x_i  <- x_i + v_i; a gene past a bound stops on it and its velocity becomes 0 (absorbing walls);
            integer genes are rounded, fixed genes never move
    p_i  <- x_i when x_i beats p_i (Deb's rules; a tie moves it too)
"""

from __future__ import annotations

from typing import Any, Mapping

import numpy as np

from gfstool.ga import constraints as cons
from gfstool.ga.batch import BatchOptimizer, fits as _fits


class ParticleSwarm(BatchOptimizer):
    """PSO over the gene space (``ga.pso`` settings)."""

    name = "pso"

    def _start(self, initial: np.ndarray | None) -> None:
        s = self.spec.pso
        n = s.population if s.population is not None else self.spec.population
        X = self.space.sample(self._rng, n)
        if initial is not None:
            X[: initial.shape[0]] = _fits(initial, n)
        self._vmax = s.vmax * self._span
        self._x = X
        self._v = self._rng.uniform(-self._vmax, self._vmax, size=X.shape) / 2.0 * self._free
        self._p = X.copy()
        self._p_cost = np.full(n, np.inf)
        self._p_viol = np.full(n, np.inf)
        self._moved = False

    def _propose(self) -> np.ndarray:
        if not self._moved:
            return self._x.copy()
        s, rng = self.spec.pso, self._rng
        n, G = self._x.shape
        kv = self._key(self._p_viol)
        if s.topology == "global":
            g = np.full(n, int(cons.order(self._p_cost, kv, self._mode)[0]))
        else:
            g = np.empty(n, dtype=np.int64)
            for i in range(n):
                hood = np.array([(i - 1) % n, i, (i + 1) % n])
                g[i] = hood[int(cons.order(self._p_cost[hood], kv[hood], self._mode)[0])]
        r1, r2 = rng.random((n, G)), rng.random((n, G))
        v = s.inertia * self._v + s.c1 * r1 * (self._p - self._x) + s.c2 * r2 * (self._p[g] - self._x)
        v = np.clip(v, -self._vmax, self._vmax) * self._free
        x = self._x + v
        out = (x < self._lo) | (x > self._hi)
        v[out] = 0.0
        self._x = self._bounded(x)
        self._v = v
        return self._x.copy()

    def _observe(self, X: np.ndarray, cost: np.ndarray, key_viol: np.ndarray, viol: np.ndarray) -> None:
        m = X.shape[0]
        self._x[:m] = X  # the repaired positions are where the particles are
        kp = self._key(self._p_viol)
        for i in range(m):
            if not cons.better(float(self._p_cost[i]), float(kp[i]), float(cost[i]), float(key_viol[i])):
                self._p[i], self._p_cost[i], self._p_viol[i] = X[i], cost[i], viol[i]
        self._moved = True

    def _algo_state(self) -> dict[str, Any]:
        return {"x": self._x.copy(), "v": self._v.copy(), "p": self._p.copy(), "p_cost": self._p_cost.copy(),
                "p_viol": self._p_viol.copy(), "moved": self._moved}

    def _load_algo(self, d: Mapping[str, Any]) -> None:
        G = self.space.size
        self._x = np.array(d["x"], dtype=float).reshape(-1, G)
        self._v = np.array(d["v"], dtype=float).reshape(-1, G)
        self._p = np.array(d["p"], dtype=float).reshape(-1, G)
        self._p_cost = np.array(d["p_cost"], dtype=float).reshape(-1)
        self._p_viol = np.array(d["p_viol"], dtype=float).reshape(-1)
        self._moved = bool(d["moved"])
        self._vmax = self.spec.pso.vmax * self._span
