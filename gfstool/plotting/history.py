"""GA history figures: best and mean cost per generation (thesis figs 2.7, 2.8)."""

from __future__ import annotations

import csv
import math
from pathlib import Path

import numpy as np

from gfstool.plotting.style import COLUMN_W, pyplot


def read_history(path: str | Path) -> dict[str, np.ndarray]:
    with open(path, newline="") as fh:
        rows = list(csv.DictReader(fh))
    if not rows or "best" not in rows[0]:  # no history, or an NSGA-II one (its figures: gfstool.pareto)
        return {}
    return {k: np.array([float(r[k]) if r[k] not in ("", "nan") else math.nan for r in rows]) for k in rows[0]}


def history_figures(history: dict[str, np.ndarray], cost_label: str = "cost J"):
    """(best figure, mean figure). The mean is over each generation's finite costs (failures excluded)."""
    plt = pyplot()
    gen = history["generation"]
    best_fig, ax = plt.subplots(figsize=(COLUMN_W, 2.3))
    ax.plot(gen, history["best"], marker="o", markersize=2.5)
    ax.set_xlabel("generation")
    ax.set_ylabel(f"best {cost_label}")
    ax.set_title("Best individual by generation")
    best_fig.tight_layout()
    mean_fig, ax = plt.subplots(figsize=(COLUMN_W, 2.3))
    ax.plot(gen, history["mean"], marker="o", markersize=2.5, label="mean")
    ax.plot(gen, history["median"], linestyle="--", label="median")
    finite = history["mean"][np.isfinite(history["mean"])]
    if finite.size and finite.max() / max(abs(finite.min()), 1e-12) > 50:
        ax.set_yscale("log")
    ax.set_xlabel("generation")
    ax.set_ylabel(cost_label)
    ax.set_title("Population cost by generation (finite costs)")
    ax.legend(frameon=False)
    mean_fig.tight_layout()
    return best_fig, mean_fig
