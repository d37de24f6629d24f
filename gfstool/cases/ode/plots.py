"""Figures of the generic closed-loop case (``case: ode``): the response (output and reference, every state,
every plant input against time) per scenario, the hand-written controller beside the tuned one; MF partitions
before/after; GA history. Built from ``OdeStudy`` runs; matplotlib imported lazily."""

from __future__ import annotations

from typing import Any

import numpy as np

from gfstool.plotting.history import run_history_figures
from gfstool.plotting.style import WIDE_W, pyplot, save


def response_figure(case, runs: dict[str, Any], scenario: int = 0):
    """One panel per signal (tracked output with the reference, each state, each plant input) against time
    for scenario ``scenario``; ``runs`` maps a label to a recorded ``Run`` (individual 0)."""
    plt = pyplot()
    loop = case.loop
    spec = case.spec
    out = spec.cost.output.strip()
    rows = [("output", out)] + [("state", x) for x in loop.states if x != out] + [("input", u) for u in loop.inputs]
    fig, axes = plt.subplots(len(rows), 1, figsize=(WIDE_W * 0.7, 1.35 * len(rows) + 0.6), sharex=True,
                             squeeze=False)
    styles = {0: dict(color="0.45", linestyle="--"), 1: dict(color="C0")}
    for k, (label, run) in enumerate(runs.items()):
        st = styles.get(k, {})
        t = run.loop.t
        for r, (kind, name) in enumerate(rows):
            ax = axes[r][0]
            if kind == "output":
                ax.plot(t, run.y[:, 0, scenario], label=label, **st)
                if k == 0:
                    ax.plot(t, run.r[:, 0, scenario], color="k", linewidth=0.7, label="reference r")
            elif kind == "state":
                ax.plot(t, run.loop.X[:, scenario, loop.states.index(name)], **st)
            else:
                ax.plot(t, run.loop.U[:, scenario, loop.inputs.index(name)], **st)
    for r, (kind, name) in enumerate(rows):
        axes[r][0].set_ylabel(f"y = {name}" if kind == "output" else name)
        if kind == "input":
            j = loop.inputs.index(name)
            for b in (loop.u_lo[scenario, j], loop.u_hi[scenario, j]):
                if np.isfinite(b):
                    axes[r][0].axhline(b, color="0.6", linewidth=0.6, linestyle=":")
    axes[0][0].legend(frameon=False, fontsize=7, loc="lower right")
    axes[-1][0].set_xlabel("time t (s)")
    fig.suptitle(f"{spec.name}: response, scenario {loop.scenarios[scenario]}", fontsize=9)
    fig.tight_layout()
    return fig


def case_figures(case, runs: dict[str, Any], out_dir: str, fis=None, run_dir: str | None = None,
                 formats: tuple[str, ...] = ("png", "svg")) -> list[str]:
    """Response per scenario from recorded runs (label -> ``Run``: the hand-written controller, and the tuned
    one when ``fis`` is given; ``OdeStudy.figure_runs``), partitions, GA history. ``case`` gives the loop's
    structure (states, inputs, scenarios, bounds) and the spec's FIS."""
    from gfstool.plotting.fis_plots import partitions_figure

    paths: list[str] = []
    for s, name in enumerate(case.loop.scenarios):
        paths += save(response_figure(case, runs, s), out_dir, f"response_{name}", formats)
    if case.spec.fis is not None:  # a pid controller has no FIS
        specs = [case.spec.fis] + ([fis] if fis is not None else [])
        labels = ["hand-written", "tuned"] if fis is not None else []
        paths += save(partitions_figure(specs, labels), out_dir, "partitions", formats)
    return paths + run_history_figures(run_dir, out_dir, "cost", formats)


__all__ = ["case_figures", "response_figure"]
