"""Several objectives from step metrics: one column per named metric, aggregated over the scenario axis as the
case's scalar cost aggregates it (``mean``, ``sum`` or ``max``).

A trace that diverged gives +inf in every objective (as a cost's failure penalty does); the optimizer treats a
row with any non-finite objective as a failed evaluation.
"""

from __future__ import annotations

import numpy as np

from gfstool.metrics.step import METRIC_NAMES, StepMetrics

OBJECTIVE_NAMES: tuple[str, ...] = METRIC_NAMES + ("overshoot_frac", "sat_frac")
OBJECTIVE_PREFIX = "objective."


def objective_values(names: tuple[str, ...] | list[str], metrics: StepMetrics, aggregate: str = "mean",
                     extra: dict[str, np.ndarray] | None = None) -> np.ndarray:
    """(P, k) objectives from metrics of shape (P, S) (or (P,)); ``extra`` supplies ``sat_frac`` (P, S)."""
    cols = []
    for name in names:
        if extra is not None and name in extra:
            v = np.asarray(extra[name], dtype=float)
        else:
            v = np.asarray(metrics.get(name), dtype=float)
        v = np.where(np.asarray(metrics.diverged, bool), np.inf, v)
        if v.ndim >= 2:
            v = v.sum(axis=-1) if aggregate == "sum" else v.max(axis=-1) if aggregate == "max" else v.mean(axis=-1)
        cols.append(v)
    return np.stack(cols, axis=-1) if cols else np.empty((np.shape(metrics.Ts)[0], 0))


def with_objectives(out: dict[str, np.ndarray], names, values: np.ndarray) -> dict[str, np.ndarray]:
    """``out`` plus ``objective.<name>`` (P,) for each column of ``values`` (P, k)."""
    for j, n in enumerate(names):
        out[OBJECTIVE_PREFIX + n] = np.asarray(values[:, j], dtype=float)
    return out
