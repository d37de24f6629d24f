"""Aggregates over a scenario set: the mean, the worst case and the conditional value at risk.

A training set or a held-out (validation) set is a list of scenarios; a result per scenario and individual
is aggregated over the scenario axis (the last one) to one number per individual. Larger is worse
(costs, metrics, violations).

- ``mean``: the arithmetic mean over scenarios;
- ``sum``: the sum;
- ``max`` (alias ``worst``): the largest value;
- ``cvar:ALPHA`` (0 < ALPHA <= 1): the mean of the worst ``ALPHA`` fraction of the scenarios, the discrete
  CVaR of Rockafellar and Uryasev (2002): with ``n`` scenarios and ``k = ALPHA n``, the ``floor(k)`` largest
  values count fully and the next one with weight ``k - floor(k)``, divided by ``k``. ``cvar:1`` is the mean
  and ``cvar:ALPHA`` for ``ALPHA <= 1/n`` is the worst case.

A non-finite value (a failed simulation's ``+inf``) propagates: the mean, the worst case and any CVaR that
includes it are ``+inf``; NaN is not a valid input (the callers have replaced it by their failure penalty).
"""

from __future__ import annotations

import math
import re

import numpy as np

from gfstool.errors import SpecError

_CVAR = re.compile(r"^cvar:(?P<alpha>[0-9]*\.?[0-9]+(?:[eE][-+]?[0-9]+)?)$")
NAMES = ("mean", "sum", "max", "worst", "cvar:ALPHA")
"""The aggregate names a spec may use (``cvar:0.2`` is the mean of the worst 20 %)."""


def parse_aggregate(name: str) -> tuple[str, float]:
    """``"cvar:0.2"`` -> ``("cvar", 0.2)``, ``"worst"`` -> ``("max", 1.0)``; a bad name raises ``SpecError``."""
    if name in ("mean", "sum"):
        return name, 1.0
    if name in ("max", "worst"):
        return "max", 1.0
    match = _CVAR.match(name)
    if match is None:
        raise SpecError(f"unknown aggregate {name!r}; known: {', '.join(NAMES)}")
    alpha = float(match["alpha"])
    if not 0.0 < alpha <= 1.0:
        raise SpecError(f"aggregate {name!r}: ALPHA must be in (0, 1]")
    return "cvar", alpha


def cvar(values: np.ndarray, alpha: float) -> np.ndarray:
    """Mean of the worst ``alpha`` fraction over the last axis: ``(..., S) -> (...)``."""
    values = np.asarray(values, dtype=float)
    n = values.shape[-1]
    k = alpha * n
    whole = math.floor(k + 1e-12)
    part = k - whole if k - whole > 1e-12 else 0.0
    ordered = -np.sort(-values, axis=-1)  # descending: worst first
    weights = np.zeros(n)
    weights[:whole] = 1.0
    if whole < n and part > 0.0:
        weights[whole] = part
    # 0 * inf would be NaN: take only the weighted columns
    used = weights > 0.0
    return (ordered[..., used] * weights[used]).sum(axis=-1) / k


def aggregate(values: np.ndarray, name: str) -> np.ndarray:
    """Aggregate ``values`` of shape ``(..., S)`` over the scenario axis by ``name`` -> ``(...)``."""
    kind, alpha = parse_aggregate(name)
    values = np.asarray(values, dtype=float)
    if values.shape[-1] == 0:
        raise SpecError("cannot aggregate over an empty scenario set")
    if kind == "mean":
        return values.mean(axis=-1)
    if kind == "sum":
        return values.sum(axis=-1)
    if kind == "max":
        return values.max(axis=-1)
    return cvar(values, alpha)


def summarize(values: np.ndarray, alpha: float = 0.2) -> dict[str, np.ndarray]:
    """The held-out report's three aggregates of ``(..., S)``: ``{"mean", "worst", "cvar"}`` each ``(...)``."""
    return {
        "mean": aggregate(values, "mean"),
        "worst": aggregate(values, "max"),
        "cvar": cvar(values, alpha),
    }
