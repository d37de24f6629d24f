"""F-4 figures (thesis figs 3.1-3.2 and ours): step responses per controller, fuzzy gains, MF partitions,
the degradation sweep. Figures are built from simulation results; matplotlib is imported lazily."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from gfstool.plotting.style import COLUMN_W, WIDE_W, pyplot, save
from gfstool.rundir import RunDir

CONDITION_TITLES = {"approach": "(a) approach (design condition)",
                    "degraded": "(b) approach, 50 % less $C_{m_\\alpha}$, $C_{m_q}$",
                    "subsonic": "(c) subsonic cruise", "supersonic": "(d) supersonic cruise"}
GAIN_LABELS = ("$K_p$ (deg/deg)", "$K_i$ (deg/(deg s))", "$K_d$ (deg s/deg)")


def step_figure(result, controller: str, reference: float = 1.0):
    """One panel per condition: pitch angle (deg) against time (s), with the reference and the 2 % band."""
    plt = pyplot()
    S = len(result.names)
    ncol = 2 if S > 1 else 1
    nrow = math.ceil(S / ncol)
    fig, axes = plt.subplots(nrow, ncol, figsize=(WIDE_W, 2.2 * nrow), squeeze=False, sharex=True)
    for s, name in enumerate(result.names):
        ax = axes[s // ncol][s % ncol]
        ax.plot(result.t, result.y[0, s], label=r"$\theta$")
        ax.axhline(reference, color="k", linestyle="--", linewidth=0.7, label="reference")
        ax.axhspan(0.98 * reference, 1.02 * reference, color="0.85", alpha=0.5, linewidth=0)
        ax.set_title(CONDITION_TITLES.get(name, name))
        ax.set_ylabel(r"pitch angle $\theta$ (deg)")
        finite = result.y[0, s][np.isfinite(result.y[0, s])]
        if finite.size and np.abs(finite).max() > 5 * abs(reference):
            ax.set_ylim(-2 * abs(reference), 3 * abs(reference))
    for ax in axes[-1]:
        ax.set_xlabel("time t (s)")
    for k in range(S, nrow * ncol):
        axes[k // ncol][k % ncol].set_visible(False)
    axes[0][0].legend(frameon=False, loc="lower right")
    fig.suptitle(f"Step response, controller {controller}", fontsize=9)
    fig.tight_layout()
    return fig


def gains_figure(result, gains: np.ndarray):
    """Kp, Ki, Kd (rows) over time for each condition (lines); ``gains (1, S, T, 3)``."""
    plt = pyplot()
    fig, axes = plt.subplots(3, 1, figsize=(COLUMN_W * 1.6, 5.0), sharex=True)
    for j, ax in enumerate(axes):
        for s, name in enumerate(result.names):
            ax.plot(result.t, gains[0, s, :, j], label=name)
        ax.set_ylabel(GAIN_LABELS[j])
    axes[-1].set_xlabel("time t (s)")
    axes[0].legend(frameon=False, ncol=2)
    axes[0].set_title("Fuzzy PID gains over time")
    fig.tight_layout()
    return fig


def sweep_figure(values: np.ndarray, results: dict[str, dict[str, Any]], param: str = "degradation"):
    """Settling time against the sweep parameter per controller; unstable points crossed; the end of each
    controller's stable region as a dashed vertical line."""
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(WIDE_W * 0.75, 3.0))
    top = 0.0
    for n, r in results.items():
        ts = np.asarray(r["Ts"], dtype=float)
        ok = np.asarray(r["stable"], dtype=bool)
        shown = np.where(np.isfinite(ts) & ok, ts, np.nan)
        line, = ax.plot(values, shown, marker="o", markersize=2.5, label=n)
        if np.isfinite(shown).any():
            top = max(top, float(np.nanmax(shown)))
        bad = ~ok
        if bad.any():
            ax.plot(values[bad], np.zeros(bad.sum()), "x", color=line.get_color(), markersize=4)
        end = r.get("region_end")
        if end is not None and end < values[-1]:
            ax.axvline(end, color=line.get_color(), linestyle="--", linewidth=0.8)
    ax.axvline(1.0, color="k", linewidth=0.5, alpha=0.5)
    ax.set_xlabel(f"{param} d (1 = 50 % less $C_{{m_\\alpha}}$, $C_{{m_q}}$)")
    ax.set_ylabel("settling time $T_s$ (s)")
    ax.set_title("Stability region: x = unstable / not settled, dashed = end of the stable region")
    ax.legend(frameon=False, fontsize=7)
    if top > 0:
        ax.set_ylim(-0.05 * top, 1.1 * top)
    fig.tight_layout()
    return fig


def case_figures(steps: dict[str, Any], gains: tuple[Any, np.ndarray] | None, fis_specs: list, reference: float,
                 cost: str, out_dir: str, run_dir: str | None = None,
                 formats: tuple[str, ...] = ("png", "svg")) -> list[str]:
    """Every F-4 figure from simulated results (``F4Study.figure_runs``): ``steps`` controller name ->
    SimResult, ``gains`` the fuzzy PID's (SimResult, gains) or None without one, ``fis_specs`` its [template,
    tuned FIS] (either None when absent), ``reference`` the step (deg), ``cost`` the history's cost name."""
    from gfstool.plotting.fis_plots import partitions_figure

    paths: list[str] = []
    for name, res in steps.items():
        paths += save(step_figure(res, name, reference), out_dir, f"step_{name}", formats)
    if gains is not None:
        paths += save(gains_figure(*gains), out_dir, "fuzzy_pid_gains", formats)
        specs = [s for s in fis_specs if s is not None]
        if specs:
            labels = ["template", "tuned"] if len(specs) == 2 else []
            units = {v.name: "normalized, (v + 2.5)/5" for v in specs[0].inputs}
            units.update({v.name: "normalized, gain / scale" for v in specs[0].outputs})
            paths += save(partitions_figure(specs, labels, units), out_dir, "fuzzy_pid_partitions", formats)
    if run_dir is not None and RunDir(run_dir).history.exists():
        from gfstool.plotting.history import history_figures, read_history

        h = read_history(RunDir(run_dir).history)
        if h:
            best, mean = history_figures(h, f"cost ({cost})")
            paths += save(best, out_dir, "history_best", formats)
            paths += save(mean, out_dir, "history_mean", formats)
    return paths


__all__ = ["case_figures", "gains_figure", "step_figure", "sweep_figure"]
