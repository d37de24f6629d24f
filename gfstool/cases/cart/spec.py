"""The two-cart experiment spec (``specs/cart.yaml``): ``CartSpec`` (the whole file) and its sections,
``CartModelSpec`` (``plant``, ``sim``, ``cart``: what ``CartModel`` compiles), ``CartCostSpec`` (``cart:``,
the metric and the cost J of eq 2.4) and ``CartValidationSpec`` (``validation:``, the held-out plants). Every
name the cost uses is checked against the plant (``check_cart_names``), the held-out set too (``check_validation``).
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any, Literal, Optional

from pydantic import Field, model_validator

from gfstool.plants.ode import PlantSpec
from gfstool.sim.closed_loop import SimSpec
from gfstool.spec.base import StrictModel, field_error
from gfstool.spec.fis import FisSpec
from gfstool.spec.genome import GenomeSpec
from gfstool.spec.wording import did_you_mean

if TYPE_CHECKING:
    from gfstool.cases.cart.model import CartModel


class CartCostSpec(StrictModel):
    """Metric and cost settings. Names (wall, masses, force_max) are plant params, so overrides reach them.

    J = t_f / time_scale + position_weight * |L - x2(t_end)|, +inf on a breach (a position above
    L + breach_tolerance) or a failed run. ``stop_on_breach`` ends a breached run at once (its J is +inf
    whatever follows); set it false to see the whole trajectory and eq 2.4 as printed (``J_eq24``).
    """

    wall: str = "L"
    band: float = Field(default=1.0, gt=0)
    breach_tolerance: float = Field(default=1e-3, ge=0)
    time_scale: float = Field(default=100.0, gt=0)
    position_weight: float = Field(default=2.0, ge=0)
    masses: list[str] = Field(default_factory=lambda: ["m1", "m2"], min_length=1)
    force_max: str = "F_max"
    positions: list[str] = Field(default_factory=lambda: ["x1", "x2"], min_length=1)
    track: str = "x2"
    stop_on_breach: bool = True
    inputs: dict[str, str] = Field(default_factory=dict)  # FIS input -> plant state (default: same name)
    outputs: dict[str, str] = Field(default_factory=dict)  # FIS output -> plant input (default: same name)

    @model_validator(mode="after")
    def _track(self) -> "CartCostSpec":
        if self.track not in self.positions:
            raise field_error(("track",), f"track {self.track!r} must be one of positions {self.positions}")
        return self


def check_cart_names(plant: PlantSpec, cart: CartCostSpec) -> None:
    """The cost's names exist in the plant (``cart.wall`` ... are params, ``cart.positions`` states), or a
    ``field_error`` at the bad one with the closest valid name."""
    params, states = list(plant.params), list(plant.states)
    named = [(("wall",), cart.wall), (("force_max",), cart.force_max),
             *((("masses", i), m) for i, m in enumerate(cart.masses))]
    for path, name in named:
        if name not in params:
            raise field_error(("cart", *path), f"{name!r} is not a plant param{did_you_mean(name, params)}; "
                                               f"params are {params}")
    for i, name in enumerate(cart.positions):
        if name not in states:
            raise field_error(("cart", "positions", i), f"{name!r} is not a plant state"
                                                         f"{did_you_mean(name, states)}; states are {states}")


class CartScenarioSpec(StrictModel):
    """One held-out plant: plant params that differ from the trained plant's (the others stay as trained)."""

    params: dict[str, float] = Field(min_length=1)


class CartValidationSpec(StrictModel):
    """Held-out plants (issue 13 item 5): never seen by the optimizer (it trains on ``plant:`` alone, the thesis's
    nominal plant), simulated once after the tune and reported per scenario (J, t_f, breach) and as the mean,
    worst and CVaR of the worst ``alpha`` share (``gfstool.metrics.aggregate.summarize``). Each scenario's
    ``params`` override the trained plant's; no scenario may be the trained plant itself, nor repeat another."""

    scenarios: dict[str, CartScenarioSpec] = Field(min_length=1)
    alpha: float = Field(default=0.2, gt=0, le=1)


def check_validation(plant: PlantSpec, validation: CartValidationSpec) -> None:
    """The held-out set names plant params, with finite values, and is disjoint from the training plant
    (``plant.params``) and free of repeats; else a ``field_error`` at the bad entry (closest param name)."""
    params = list(plant.params)
    trained = {k: float(v) for k, v in plant.params.items()}
    seen: dict[tuple, str] = {}
    for s, sc in validation.scenarios.items():
        for p, v in sc.params.items():
            loc = ("validation", "scenarios", s, "params", p)
            if p not in params:
                raise field_error(loc, f"{p!r} is not a plant param{did_you_mean(p, params)}; params are {params}")
            if not math.isfinite(v):
                raise field_error(loc, f"must be a finite number, got {v}")
        full = {**trained, **{k: float(v) for k, v in sc.params.items()}}
        if full == trained:
            raise field_error(("validation", "scenarios", s), f"held-out scenario {s!r} is the trained plant itself "
                              "(every param as in plant.params): the held-out set must be disjoint from the "
                              "training set; change that scenario's params, or drop the held-out set with "
                              "--set validation=null")
        key = tuple(sorted(full.items()))
        if key in seen:
            raise field_error(("validation", "scenarios", s), f"held-out scenario {s!r} is the held-out scenario "
                              f"{seen[key]!r} again (the same plant params)")
        seen[key] = s


class CartModelSpec(StrictModel):
    plant: PlantSpec
    sim: SimSpec = Field(default_factory=SimSpec)
    cart: CartCostSpec = Field(default_factory=CartCostSpec)

    @model_validator(mode="after")
    def _names(self) -> "CartModelSpec":
        check_cart_names(self.plant, self.cart)
        return self


class CartSpec(StrictModel):
    """Top level of a cart experiment spec (``specs/cart.yaml``)."""

    case: Literal["cart"]
    name: str = "cart"
    plant: PlantSpec
    sim: SimSpec = Field(default_factory=SimSpec)
    cart: CartCostSpec = Field(default_factory=CartCostSpec)
    fis: FisSpec
    genome: Optional[GenomeSpec] = None
    ga: Optional[dict[str, Any]] = None
    validation: Optional[CartValidationSpec] = None

    @model_validator(mode="after")
    def _names(self) -> "CartSpec":
        check_cart_names(self.plant, self.cart)
        if self.validation is not None:
            check_validation(self.plant, self.validation)
        return self

    def cart_model(self) -> "CartModel":
        from gfstool.cases.cart.model import CartModel

        return CartModel.from_spec(CartModelSpec(plant=self.plant, sim=self.sim, cart=self.cart))


__all__ = ["CartCostSpec", "CartModelSpec", "CartScenarioSpec", "CartSpec", "CartValidationSpec", "check_cart_names",
           "check_validation"]
