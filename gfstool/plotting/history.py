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


def run_history_figures(run_dir: str | Path | None, out_dir: str | Path, cost_label: str,
                        formats: tuple[str, ...], prefix: str = "") -> list[str]:
    """``history_figures`` of a run directory's history.csv saved as ``{prefix}history_best`` and
    ``{prefix}history_mean``; the paths written ([] without a run directory, a history, or a GA history)."""
    from gfstool.plotting.style import save
    from gfstool.rundir import RunDir

    if run_dir is None or not RunDir(run_dir).history.exists():
        return []
    hist = read_history(RunDir(run_dir).history)
    if not hist:
        return []
    best, mean = history_figures(hist, cost_label)
    paths = save(best, out_dir, f"{prefix}history_best", formats)
    return paths + save(mean, out_dir, f"{prefix}history_mean", formats)


def study_figure(histories: dict[int, dict[str, np.ndarray]], cost_label: str = "cost"):
    """The spread of a seed study: each seed's best cost per evaluation count (thin lines), their median and
    their min-max band, on the evaluations every seed reached (histories may differ in length)."""
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(COLUMN_W, 2.5))
    for seed, h in sorted(histories.items()):
        ax.step(h["evaluations"], h["best"], where="post", color="0.65", linewidth=0.6)
    grids = [h for h in histories.values() if h and np.isfinite(h["best"]).any()]
    if grids:
        n = min(len(h["best"]) for h in grids)
        ev = np.median(np.stack([h["evaluations"][:n] for h in grids]), axis=0)
        best = np.stack([h["best"][:n] for h in grids])
        with np.errstate(invalid="ignore"):
            lo, med, hi = np.nanmin(best, 0), np.nanmedian(best, 0), np.nanmax(best, 0)
        ax.fill_between(ev, lo, hi, step="post", alpha=0.2, label=f"min-max of {len(grids)} seeds")
        ax.step(ev, med, where="post", color="C0", label="median")
    ax.set_xlabel("evaluations")
    ax.set_ylabel(f"best {cost_label}")
    ax.set_title(f"Seed study: best so far ({len(histories)} seeds)")
    ax.legend(frameon=False)
    fig.tight_layout()
    return fig


def study_figures(study_dir: str | Path, out_dir: str | Path, formats: tuple[str, ...]) -> list[str]:
    """Draw ``study_dir/study.json``'s seeds (their history.csv files) into ``out_dir``; the paths written."""
    import json

    from gfstool.plotting.style import save
    from gfstool.rundir import RunDir

    root = Path(study_dir)
    info = json.loads((root / "study.json").read_text())
    histories = {}
    for run in info.get("runs", []):
        rd = RunDir(Path(run["out"]) if Path(run["out"]).is_absolute() else root / Path(run["out"]).name)
        if not rd.history.exists():
            rd = RunDir(root / f"seed-{run['seed']}")  # the study directory was moved
        if rd.history.exists():
            histories[int(run["seed"])] = read_history(rd.history)
    fig = study_figure(histories)
    return save(fig, out_dir, "study_history", formats)
