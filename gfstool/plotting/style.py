"""A paper style for every gfstool figure, and saving in several formats atomically."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Iterable

from gfstool.files import atomic_target

PAPER_RC = {
    "figure.dpi": 110,
    "savefig.dpi": 200,
    "savefig.bbox": "tight",
    "font.size": 9,
    "axes.titlesize": 9,
    "axes.labelsize": 9,
    "legend.fontsize": 8,
    "xtick.labelsize": 8,
    "ytick.labelsize": 8,
    "axes.grid": True,
    "grid.alpha": 0.3,
    "grid.linewidth": 0.5,
    "lines.linewidth": 1.2,
    "axes.spines.top": False,
    "axes.spines.right": False,
    "svg.fonttype": "none",
}

#: single-column width of a two-column paper, inches
COLUMN_W = 3.5
WIDE_W = 7.0


def pyplot():
    """matplotlib.pyplot with the paper style applied (imported on first use)."""
    import matplotlib.pyplot as plt

    plt.rcParams.update(PAPER_RC)
    return plt


def save(fig, out_dir: str | os.PathLike[str], stem: str, formats: Iterable[str] = ("png", "svg")) -> list[str]:
    """Save ``fig`` as ``out_dir/stem.<fmt>`` for each format, each written to a temporary file then renamed;
    closes the figure. Returns the paths written."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    paths = []
    for fmt in formats:
        target = out / f"{stem}.{fmt}"
        with atomic_target(target, suffix=f".{fmt}") as tmp:
            fig.savefig(tmp, format=fmt)
        paths.append(str(target))
    import matplotlib.pyplot as plt

    plt.close(fig)
    return paths
