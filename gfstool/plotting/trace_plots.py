"""Rule activity along a closed-loop trajectory: the control and the FIS inputs over time, each input's term
memberships (the hand-over between terms), and a heatmap of every rule's firing strength under them.
Draws a ``RuleTrace``; never re-simulates."""

from __future__ import annotations

import numpy as np

from gfstool.fis.compiled import compile_fis
from gfstool.fis.explain import RuleTrace, memberships
from gfstool.plotting.style import WIDE_W, pyplot


def _edges(t: np.ndarray) -> np.ndarray:
    """Cell edges around sample times (midpoints; the ends extended by half an interval)."""
    if t.size < 2:
        return np.array([t[0] - 0.5, t[0] + 0.5]) if t.size else np.array([0.0, 1.0])
    mid = 0.5 * (t[1:] + t[:-1])
    return np.concatenate([[t[0] - (mid[0] - t[0])], mid, [t[-1] + (t[-1] - mid[-1])]])


def rule_activation_figure(tr: RuleTrace, t_max: float | None = None):
    """Control and inputs (top), term memberships per input, rule-strength heatmap (bottom) on one time axis."""
    plt = pyplot()
    spec = tr.spec
    c = compile_fis(spec)
    texts = tr.rule_texts
    n_in = len(spec.inputs)
    R = len(texts)
    heights = [1.0, 1.0] + [0.8] * n_in + [max(1.2, 0.16 * R)]
    fig, axes = plt.subplots(len(heights), 1, figsize=(WIDE_W, sum(heights) + 0.8), sharex=True,
                             gridspec_kw={"height_ratios": heights})
    t = tr.t
    ax = axes[0]
    for q, o in enumerate(spec.outputs):
        ax.plot(t, tr.control[:, q], lw=0.9, label=f"{o.name} (FIS)")
        if np.isfinite(tr.simulated[:, q]).any():
            ax.plot(t, tr.simulated[:, q], lw=0.6, ls="--", label=f"{o.name} (applied)")
    ax.set_ylabel("control")
    ax.legend(loc="upper right", frameon=False, ncol=2)
    ax.set_title(f"FIS {spec.name}: rule activity, scenario {tr.scenario!r}")
    ax = axes[1]
    for j, v in enumerate(spec.inputs):  # the trajectory as the FIS sees it, each input on its own range
        lo, hi = v.range
        ax.plot(t, (tr.inputs[:, j] - lo) / (hi - lo), lw=0.9, label=f"{v.name} in [{lo:g}, {hi:g}]")
    ax.set_ylabel("inputs\n(share of range)")
    ax.legend(loc="upper right", frameon=False, ncol=n_in, fontsize=7)
    mu = memberships(c, tr.inputs)  # (T, Mi)
    for j, v in enumerate(spec.inputs):
        ax = axes[2 + j]
        for k, term in enumerate(v.terms):
            ax.plot(t, mu[:, int(c.in_start[j]) + k], lw=0.9, label=term.name)
        ax.set_ylim(-0.05, 1.05)
        ax.set_ylabel(f"{v.name}\nterms")
        ax.legend(loc="upper right", frameon=False, ncol=len(v.terms), fontsize=7)
    ax = axes[-1]
    mesh = ax.pcolormesh(_edges(t), np.arange(R + 1) + 0.5, tr.strengths.T, cmap="viridis", vmin=0, vmax=1,
                         shading="flat", rasterized=True)
    ax.set_yticks(np.arange(1, R + 1))
    ax.set_yticklabels([f"{r + 1}: {texts[r].replace('if ', '').split(' then ')[0]}" for r in range(R)],
                       fontsize=max(4, min(7, 300 // max(R, 1))))
    ax.invert_yaxis()
    ax.set_xlabel("t (s)")
    ax.grid(False)
    fig.colorbar(mesh, ax=axes, label="firing strength", fraction=0.025, pad=0.01)
    if t_max is not None:
        ax.set_xlim(t[0] if t.size else 0, t_max)
    return fig


__all__ = ["rule_activation_figure"]
