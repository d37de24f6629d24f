"""CMA-ES with IPOP restarts (Auger & Hansen 2005) on the ``cmaes`` package; integer genes by CMA-ES with
margin (``cmaes.CMAwM``, Hamano et al. 2022).

The search runs in the unit box of the free genes, ``u = (x - lower) / (upper - lower)`` (fixed genes stay at
their value), so ``sigma0`` is a fraction of every gene's range; an integer gene of range k has the k + 1
values ``0, 1/k, ..., 1`` there. The package keeps its samples inside the box (resampling, then clipping);
the problem's repair is applied after decoding, and CMA-ES learns from the sample it drew with the cost of
the repaired genome. The first run starts at the first seed genome (``initial``) or at a uniform random
point; when the package's stopping rules fire (flat costs, a collapsed or exploding step size, an
ill-conditioned covariance), a restart begins at a uniform random point with the population multiplied by
``cmaes.increase``. Costs are ranked by Deb's rules through ``deb_values``. A batch cut by the budget is
not told (the run ends with it).

The package draws its normal deviates from ``self._cma._rng.randn``; here that is the optimizer's own
``Generator`` (``_Normal``), and the package's instance state is written field by field into the state dict
(``encode``/``decode``), so a resumed run continues bit for bit.
"""

from __future__ import annotations

import math
from typing import Any, Mapping

import numpy as np

from gfstool.errors import SpecError
from gfstool.ga.batch import BatchOptimizer, deb_values


class _Normal:
    """What the ``cmaes`` package asks of its random state: ``randn(n)``, from our Generator."""

    def __init__(self, rng: np.random.Generator) -> None:
        self.rng = rng

    def randn(self, *shape: int) -> np.ndarray:
        return self.rng.standard_normal(shape)


def _kinds() -> dict[str, type]:
    from cmaes import CMA, CMAwM

    return {"CMA": CMA, "CMAwM": CMAwM}


def encode(obj: Any) -> dict[str, Any]:
    """The instance state of a ``cmaes.CMA`` / ``CMAwM`` as tagged plain data (its random state left out).
    TypeError for a field of a type not listed (a package version this code does not know)."""
    fields: dict[str, Any] = {}
    for k, v in vars(obj).items():
        if k == "_rng":
            continue
        fields[k] = _enc(v)
    return {"class": type(obj).__name__, "fields": fields}


def _enc(v: Any) -> dict[str, Any]:
    if type(v).__name__ in _kinds():
        return {"t": "obj", "v": encode(v)}
    if isinstance(v, np.ndarray):
        return {"t": "nd", "v": v.copy()}
    if isinstance(v, (bool, np.bool_)):
        return {"t": "npb" if isinstance(v, np.bool_) else "b", "v": bool(v)}
    if isinstance(v, np.floating):
        return {"t": "npf", "dtype": v.dtype.str, "v": float(v)}
    if isinstance(v, np.integer):
        return {"t": "npi", "dtype": v.dtype.str, "v": int(v)}
    if isinstance(v, float):
        return {"t": "f", "v": v}
    if isinstance(v, int):
        return {"t": "i", "v": v}
    if v is None:
        return {"t": "none"}
    raise TypeError(f"cannot save a cmaes field of type {type(v).__name__}")


def decode(d: Mapping[str, Any], rng: np.random.Generator) -> Any:
    """Inverse of ``encode``; the object draws from ``rng``."""
    cls = _kinds()[d["class"]]
    obj = cls.__new__(cls)
    for k, v in d["fields"].items():
        obj.__dict__[k] = _dec(v, rng)
    if cls.__name__ == "CMA":
        obj.__dict__["_rng"] = _Normal(rng)
    return obj


def _dec(v: Mapping[str, Any], rng: np.random.Generator) -> Any:
    t = v["t"]
    if t == "obj":
        return decode(v["v"], rng)
    if t == "nd":
        return np.array(v["v"])
    if t in ("npf", "npi"):
        return np.dtype(v["dtype"]).type(v["v"])
    if t == "npb":
        return np.bool_(v["v"])
    return {"b": bool, "f": float, "i": int}[t](v["v"]) if t != "none" else None


class CmaEs(BatchOptimizer):
    """IPOP-CMA-ES over the gene space (``ga.cmaes`` settings)."""

    name = "cmaes"

    def _start(self, initial: np.ndarray | None) -> None:
        self._idx = np.flatnonzero(self._free)
        self._int = self.space.integer[self._idx]
        self._restarts = 0
        self._pop0 = self.spec.cmaes.population
        self._raw = np.empty((0, self._idx.size))
        self._cma: Any = None
        self._spent = False
        if self._idx.size:
            u0 = (self._rng.random(self._idx.size) if initial is None else
                  (initial[0, self._idx] - self._lo[self._idx]) / self._span[self._idx])
            self._new_run(np.clip(u0, 0.0, 1.0))

    def _new_run(self, mean: np.ndarray) -> None:
        from cmaes import CMA, CMAwM

        n = self._idx.size
        s = self.spec.cmaes
        pop = None
        if self._pop0 is not None or self._restarts:
            base = self._pop0 if self._pop0 is not None else 4 + math.floor(3 * math.log(n))
            pop = max(2, int(round(base * s.increase ** self._restarts)))
        bounds = np.tile([0.0, 1.0], (n, 1))
        try:
            if self._int.any():
                steps = np.where(self._int, 1.0 / self._span[self._idx], 0.0)
                opt: Any = CMAwM(mean=mean, sigma=s.sigma0, bounds=bounds, steps=steps, population_size=pop)
                inner = opt._cma
            else:
                opt = inner = CMA(mean=mean, sigma=s.sigma0, bounds=bounds, population_size=pop)
        except AssertionError as exc:  # the package validates its arguments with assert
            raise SpecError(f"ga.cmaes: the cmaes package refused the settings: {exc}") from None
        inner._rng = _Normal(self._rng)
        # never read before it is written (should_stop looks at it after _funhist_term generations, when every
        # slot has been filled); np.empty's arbitrary bits would make two identical runs' states differ
        inner._funhist_values = np.full(inner._funhist_values.shape, np.nan)
        self._cma = opt

    def _propose(self) -> np.ndarray:
        G = self.space.size
        if self._cma is None:  # every gene fixed: one genome to evaluate
            if self._spent:
                return np.empty((0, G))
            self._spent = True
            return self._lo[None, :].copy()
        enc, raw = [], []
        for _ in range(self._cma.population_size):
            if self._int.any():
                e, r = self._cma.ask()
            else:
                e = r = self._cma.ask()
            enc.append(e)
            raw.append(r)
        self._raw = np.array(raw)
        X = np.tile(self._lo, (len(enc), 1))
        X[:, self._idx] = self._lo[self._idx] + np.array(enc) * self._span[self._idx]
        return self._bounded(X)

    def _observe(self, X: np.ndarray, cost: np.ndarray, key_viol: np.ndarray, viol: np.ndarray) -> None:
        if self._cma is None or X.shape[0] < self._cma.population_size:
            return
        vals = deb_values(cost, key_viol)
        self._cma.tell([(self._raw[i], float(vals[i])) for i in range(X.shape[0])])
        if self._cma.should_stop():
            self._restarts += 1
            self._new_run(self._rng.random(self._idx.size))

    @property
    def restarts(self) -> int:
        """Restarts so far (0 during the first run)."""
        return self._restarts

    def _algo_state(self) -> dict[str, Any]:
        return {"restarts": self._restarts, "raw": self._raw.copy(), "spent": self._spent,
                "cma": None if self._cma is None else encode(self._cma)}

    def _load_algo(self, d: Mapping[str, Any]) -> None:
        self._idx = np.flatnonzero(self._free)
        self._int = self.space.integer[self._idx]
        self._pop0 = self.spec.cmaes.population
        self._restarts = int(d["restarts"])
        self._raw = np.array(d["raw"], dtype=float).reshape(-1, self._idx.size)
        self._spent = bool(d["spent"])
        self._cma = None if d["cma"] is None else decode(d["cma"], self._rng)
