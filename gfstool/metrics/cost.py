"""Named weighted sums of step metrics, with a penalty for failed simulations.

A cost is ``sum_k w_k * metric_k`` per trace, then aggregated over the scenario axis (``mean``, ``sum`` or
``max``) to one number per individual. Any trace that diverged, or whose weighted sum is not finite (an
undefined metric such as a never-reached rise or a never-settled response, a NaN), costs
``failure_penalty`` instead.

Choice of penalty: the default is ``+inf``. The contract (``docs/internals.md``) is that a NaN/inf cost can
never become the GA's best, and an infinite penalty cannot be beaten by a legitimate but huge finite cost,
which a fixed finite penalty can (the author's C code returned 101 for |y| > 1000, smaller than a badly
oscillating but "stable" cost of e.g. Ts + 3 * 40 overshoot). A finite penalty can be configured for GAs
that rank with arithmetic on costs.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import numpy as np
from pydantic import Field, field_validator

from gfstool.errors import SimulationError
from gfstool.metrics.step import METRIC_NAMES, StepMetrics
from gfstool.spec.base import StrictModel

_TERM_NAMES = METRIC_NAMES + ("overshoot_frac", "sat_frac")


@dataclass(frozen=True)
class WeightedCost:
    """A named weighted sum of metrics. ``terms`` is ``((metric, weight), ...)``."""

    name: str
    terms: tuple[tuple[str, float], ...]
    aggregate: Literal["mean", "sum", "max"] = "mean"
    failure_penalty: float = math.inf

    def __post_init__(self) -> None:
        for metric, _ in self.terms:
            if metric not in _TERM_NAMES:
                raise SimulationError(f"cost {self.name!r}: unknown metric {metric!r}; known: {', '.join(_TERM_NAMES)}")
        if self.aggregate not in ("mean", "sum", "max"):
            raise SimulationError(f"cost {self.name!r}: aggregate must be mean, sum or max")


ORIGINAL = WeightedCost("original", (("Ts", 1.0),))
MODIFIED = WeightedCost("modified", (("Ts", 1.0), ("overshoot_frac", 3.0), ("Tr", 1.0), ("Tp", 1.0)))
"""The thesis's two costs. The overshoot enters ``modified`` as a fraction (0.396, not 39.6 %), as in the
author's C code ``ts + 3*os + tr + tp`` with ``os = max/xf - 1``."""


def trace_cost(cost: WeightedCost, metrics: StepMetrics, extra: dict[str, np.ndarray] | None = None) -> np.ndarray:
    """Weighted sum per trace, shape of the metrics ``(...)``; failures get ``cost.failure_penalty``.

    ``extra`` supplies metrics not in ``StepMetrics`` (``sat_frac``: fraction of samples the actuator was
    saturated).
    """
    total = np.zeros(np.shape(metrics.Ts))
    for name, w in cost.terms:
        if w == 0:
            continue  # 0 * inf would be NaN
        if extra is not None and name in extra:
            val = np.asarray(extra[name], dtype=float)
        elif name == "sat_frac":
            raise SimulationError(f"cost {cost.name!r}: metric 'sat_frac' needs the simulation's saturation record")
        else:
            val = metrics.get(name)
        total = total + w * val
    bad = metrics.diverged | ~np.isfinite(total)
    return np.where(bad, cost.failure_penalty, total)


def weighted_cost(cost: WeightedCost, metrics: StepMetrics, extra: dict[str, np.ndarray] | None = None) -> np.ndarray:
    """Cost per individual: metrics of shape ``(P, S)`` -> ``(P,)`` aggregated over scenarios."""
    per = trace_cost(cost, metrics, extra)
    if per.ndim < 2:
        return per
    if cost.aggregate == "sum":
        return per.sum(axis=-1)
    if cost.aggregate == "max":
        return per.max(axis=-1)
    return per.mean(axis=-1)


class CostSpec(StrictModel):
    """YAML form: ``{terms: {Ts: 1, overshoot_frac: 3}, aggregate: mean, failure_penalty: .inf}``."""

    terms: dict[str, float] = Field(min_length=1)
    aggregate: Literal["mean", "sum", "max"] = "mean"
    failure_penalty: float = math.inf

    @field_validator("terms")
    @classmethod
    def _known(cls, v: dict[str, float]) -> dict[str, float]:
        for k, w in v.items():
            if k not in _TERM_NAMES:
                raise ValueError(f"unknown metric {k!r}; known: {', '.join(_TERM_NAMES)}")
            if not math.isfinite(w):
                raise ValueError(f"weight of {k!r} must be finite")
        return v

    @field_validator("failure_penalty")
    @classmethod
    def _not_nan(cls, v: float) -> float:
        if math.isnan(v):
            raise ValueError("failure_penalty must not be NaN")
        return v

    def compile(self, name: str) -> WeightedCost:
        return WeightedCost(name, tuple(self.terms.items()), self.aggregate, self.failure_penalty)
