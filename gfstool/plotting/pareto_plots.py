"""The Pareto-front figure of an NSGA-II run: every pair of objectives as a scatter of the front members (the
remaining objective, for three, as colour), the picked member circled and other results (``marks``, e.g. the
best of a single-cost run evaluated on the same objectives) as stars. Drawn from pareto.csv, never simulated."""

from __future__ import annotations

from itertools import combinations
from typing import Any, Mapping

import numpy as np

from gfstool.plotting.style import COLUMN_W, WIDE_W, pyplot

#: units of the step-metric objectives (gfstool.metrics.step); a case with other objectives passes its own
UNITS = {"Ts": "s", "Tr": "s", "Tp": "s", "overshoot": "%", "undershoot": "%", "effort": "deg s",
         "energy": "deg² s", "Mp": "deg", "FV": "deg"}


def _label(name: str, units: Mapping[str, str]) -> str:
    u = units.get(name)
    return f"{name} ({u})" if u else name


def front_figure(front: dict[str, Any], marks: dict[str, np.ndarray] | None = None, title: str | None = None,
                 units: Mapping[str, str] | None = None):
    """Figure of ``front`` (``gfstool.pareto.read_front``); ``marks``: {label: objectives (k,)}; ``units``:
    {objective: unit} for the axis labels (default ``UNITS``)."""
    units = UNITS if units is None else units
    plt = pyplot()
    names = list(front["objectives"])
    F = np.asarray(front["F"], dtype=float).reshape(-1, len(names))
    pairs = list(combinations(range(len(names)), 2))
    cols = min(len(pairs), 3)
    rows = -(-len(pairs) // cols)
    fig, axes = plt.subplots(rows, cols, figsize=(WIDE_W if cols > 1 else COLUMN_W, 2.5 * rows), squeeze=False)
    colour = len(names) == 3
    for ax, (a, b) in zip(axes.ravel(), pairs):
        c = None
        if colour:
            third = ({0, 1, 2} - {a, b}).pop()
            c = F[:, third]
        sc = ax.scatter(F[:, a], F[:, b], c=c, s=16, label="front members", zorder=2,
                        **({"cmap": "viridis"} if colour else {}))
        if colour:
            fig.colorbar(sc, ax=ax, shrink=0.85).set_label(_label(names[third], units))
        p = front.get("picked")
        if p is not None and F.shape[0]:
            ax.scatter(F[p, a], F[p, b], s=90, facecolors="none", edgecolors="tab:red", linewidths=1.3,
                       label="picked (best.fis)", zorder=3)
        for i, (lab, v) in enumerate((marks or {}).items()):
            v = np.asarray(v, dtype=float)
            ax.scatter(v[a], v[b], marker="*", s=110, color=f"C{(i + 1) % 10}", edgecolors="black",
                       linewidths=0.5, label=lab, zorder=4)
        ax.set_xlabel(_label(names[a], units))
        ax.set_ylabel(_label(names[b], units))
    for ax in axes.ravel()[len(pairs):]:
        ax.set_visible(False)
    handles, labels = axes.ravel()[0].get_legend_handles_labels()
    fig.suptitle(title or f"Pareto front ({F.shape[0]} members)")
    fig.tight_layout(rect=(0, 0.1, 1, 1))
    fig.legend(handles, labels, frameon=False, loc="lower center", ncol=len(labels))
    return fig
