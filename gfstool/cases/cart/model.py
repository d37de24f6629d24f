"""The two-cart model of thesis chapter 2: ``CartModel`` (the compiled plant, how to integrate it, how to score
it), its metrics, the cost J (eq 2.4, made safe) and the rigid-body limit.

``load_cart_case(path)`` reads the ``plant``, ``sim`` and ``cart`` sections (``specs/cart_plant.yaml``) into a
``CartModel``;
``evaluate_cart(fis, params (P), case)`` runs P closed-loop simulations (numba, or ``backend="reference"``
for scipy) and returns a dict of (P,) arrays; ``cart_trajectory`` gives one individual's time histories.
Definitions and the two traps of eq 2.4 are in docs/cart.md.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass
from typing import Literal

import numpy as np

from gfstool.cases.cart.spec import CartCostSpec, CartModelSpec
from gfstool.errors import SpecError
from gfstool.fis.compiled import CompiledFis, FisParams
from gfstool.plants.ode import CompiledPlant, compile_plant
from gfstool.sim import kernel as kn
from gfstool.sim.closed_loop import LoopResult, Monitor, SimSpec, Wiring, simulate
from gfstool.spec.base import validate
from gfstool.spec.yamlload import load_yaml

Backend = Literal["fast", "reference"]


@dataclass(frozen=True, eq=False)
class CartModel:
    """A compiled cart model: the plant, how to integrate it, how to score it."""

    spec: CartModelSpec
    plant: CompiledPlant
    sim: SimSpec
    cost: CartCostSpec

    @classmethod
    def from_spec(cls, spec: CartModelSpec) -> "CartModel":
        plant = compile_plant(spec.plant)
        case = cls(spec, plant, spec.sim, spec.cart)
        for name in [spec.cart.wall, spec.cart.force_max, *spec.cart.masses]:
            plant.param(name)  # SpecError naming the missing param
        for name in [*spec.cart.positions]:
            if name not in plant.states:
                raise SpecError(f"cart.positions: {name!r} is not a plant state; states are {list(plant.states)}")
        return case

    def with_params(self, **values: float) -> "CartModel":
        return CartModel(self.spec, self.plant.with_params(**values), self.sim, self.cost)

    def with_sim(self, **values) -> "CartModel":
        return CartModel(self.spec, self.plant, self.sim.model_copy(update=values), self.cost)

    @property
    def wall(self) -> float:
        return self.plant.param(self.cost.wall)

    @property
    def total_mass(self) -> float:
        return sum(self.plant.param(m) for m in self.cost.masses)

    def monitor(self) -> Monitor:
        st = self.plant.states
        stop = self.wall + self.cost.breach_tolerance if self.cost.stop_on_breach else math.inf
        return Monitor(track=st.index(self.cost.track), target=self.wall, band=self.cost.band,
                       stop_idx=tuple(st.index(s) for s in self.cost.positions), stop_limit=stop)


def load_cart_case(path: str | os.PathLike[str]) -> CartModel:
    """Read plant/sim/cart sections of a YAML file (other top-level keys are ignored)."""
    data, lines = load_yaml(path)
    if not isinstance(data, dict) or "plant" not in data:
        raise SpecError(f"{path}: expected a mapping with a 'plant' section")
    sub = {k: data[k] for k in ("plant", "sim", "cart") if k in data}
    return CartModel.from_spec(validate(CartModelSpec, sub, lines))


def rigid_body_limit(M: float | np.ndarray, L: float = 100.0, F: float = 1.0, band: float = 1.0):
    """Thesis 2.2.1: bang-bang on one rigid body of mass M, full force over L/2 then full braking, reaching
    L - band at ``t = 2 sqrt(L M / F) - sqrt(2 band M / F)`` (L = 100, F = 1, band = 1:
    ``2 sqrt(100 M) - sqrt(2 M)``). Returns (t (s), J_min = t / 100)."""
    M = np.asarray(M, dtype=float)
    t = 2.0 * np.sqrt(L * M / F) - np.sqrt(2.0 * band * M / F)
    return t, t / 100.0


def _metrics(case: CartModel, r: LoopResult) -> dict[str, np.ndarray]:
    st = case.plant.states
    c = case.cost
    L = case.wall
    i_track = st.index(c.track)
    x_track_final = r.x_final[:, i_track]
    pos_max = np.stack([r.x_max[:, st.index(s)] for s in c.positions], axis=1)
    breach = pos_max.max(axis=1) > L + c.breach_tolerance
    failed = ~np.isin(r.status, (kn.ST_OK, kn.ST_REST, kn.ST_BREACH, kn.ST_TAIL))
    t_f = r.t_out
    J_eq24 = t_f / c.time_scale + c.position_weight * (L - x_track_final)
    J = t_f / c.time_scale + c.position_weight * np.abs(L - x_track_final)
    J_completed = np.where(failed, np.inf, J)
    J = np.where(breach | failed, np.inf, J)
    # constraint violation: metres past the tolerated wall (graded only when the run is not stopped at it)
    depth = np.where(failed, np.nan, np.maximum(pos_max.max(axis=1) - (L + c.breach_tolerance), 0.0))
    stopped = r.status == kn.ST_BREACH
    t_lim, J_lim = rigid_body_limit(case.total_mass, L, case.plant.param(c.force_max), c.band)
    out = {
        "J": J,
        "J_completed": J_completed,
        "breach_depth": depth,
        "J_eq24": np.where(stopped | failed, np.nan, J_eq24),
        "t_f": np.where(stopped, np.nan, t_f),
        f"{c.track}_final": np.where(stopped, np.nan, x_track_final),
        "breach": breach,
        "failed": failed,
        "status": r.status,
        "effort": r.effort.sum(axis=1),
        "limit_J": np.full(len(J), float(J_lim)),
        "limit_t": np.full(len(J), float(t_lim)),
        "nfev": r.nfev,
    }
    for k, s in enumerate(c.positions):
        out[f"{s}_max"] = pos_max[:, k]
    out["J_ratio"] = J / J_lim
    return out


def evaluate_cart(fis: CompiledFis, params: FisParams | None, case: CartModel,
                  backend: Backend = "fast") -> dict[str, np.ndarray]:
    """Closed-loop metrics of P individuals, each a (P,) array: J (+inf on breach/failure), J_completed (+inf on
    failure only), breach_depth (m past L + breach_tolerance, >= 0; NaN on failure), J_eq24 (eq 2.4 as
    printed), t_f, x2_final, x1_max, x2_max, breach, failed, status, effort (integral of |F| dt, N s),
    limit_J and limit_t (rigid-body limit), J_ratio = J / limit_J, nfev."""
    params = fis.params(1) if params is None else params
    wiring = Wiring.by_name(fis, case.plant, case.cost.inputs, case.cost.outputs)
    if backend == "fast":
        r = simulate(fis, params, case.plant, case.sim, wiring, case.monitor())
    elif backend == "reference":
        from gfstool.sim.reference import simulate_reference
        r = simulate_reference(fis, params, case.plant, case.sim, wiring, case.monitor())
    else:
        raise SpecError(f"backend must be 'fast' or 'reference', got {backend!r}")
    return _metrics(case, r)


def cart_trajectory(fis: CompiledFis, params: FisParams | None, case: CartModel, individual: int = 0,
                    backend: Backend = "fast", max_points: int = 2_000_000) -> dict[str, np.ndarray]:
    """Time histories of one individual at the integrator's accepted steps: t and every state and input
    (t, x1, x2, v1, v2, F for the cart)."""
    params = fis.params(1) if params is None else params
    sub = FisParams(params.in_params[individual:individual + 1], params.out_params[individual:individual + 1],
                    params.cons[individual:individual + 1])
    wiring = Wiring.by_name(fis, case.plant, case.cost.inputs, case.cost.outputs)
    if backend == "fast":
        r = simulate(fis, sub, case.plant, case.sim, wiring, case.monitor(), record=max_points)
    else:
        from gfstool.sim.reference import simulate_reference
        r = simulate_reference(fis, sub, case.plant, case.sim, wiring, case.monitor(), record=True)
    tr = r.trajectories[0]
    names = ["t", *case.plant.states, *case.plant.inputs]
    return {name: tr[:, k].copy() for k, name in enumerate(names)}


__all__ = ["CartModel", "cart_trajectory", "evaluate_cart", "load_cart_case", "rigid_body_limit"]
