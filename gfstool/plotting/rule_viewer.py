"""MATLAB-style rule viewer of one explained point (``gfstool explain --plot``): one row per rule, the input
MFs with the input marked and the part that fired shaded, the implied output sets, and a last row with the
aggregated set and the crisp value. Draws an ``Explanation``; never re-evaluates the FIS."""

from __future__ import annotations

import numpy as np

from gfstool.fis.explain import Explanation
from gfstool.fis.membership import term_membership
from gfstool.plotting.style import pyplot


def rule_viewer_figure(e: Explanation, max_rules: int = 40):
    """Figure of ``e``; rules beyond ``max_rules`` (by strength) are left out and the title says so."""
    plt = pyplot()
    spec = e.spec
    mamdani = spec.type != "sugeno" and spec.defuzzification != "wtaver"
    rules = sorted(e.rules, key=lambda r: -r.strength)[:max_rules]
    rules.sort(key=lambda r: r.index)
    n_in, n_out = len(spec.inputs), len(spec.outputs)
    nrow = len(rules) + 1
    fig, axes = plt.subplots(nrow, n_in + n_out, figsize=(1.7 * (n_in + n_out) + 1.2, 0.42 * nrow + 0.9),
                             squeeze=False, sharex="col")
    by_input = {v.name: v for v in spec.inputs}
    for i, r in enumerate(rules):
        for j, v in enumerate(spec.inputs):
            ax = axes[i][j]
            x = np.linspace(*v.range, 401)
            ante = next((a for a in r.antecedents if a["input"] == v.name), None)
            if ante is not None:
                name = ante["term"]
                neg = name.startswith("not ")
                t = next(t for t in by_input[v.name].terms if t.name == (name[4:] if neg else name))
                mu = term_membership(t.type, t.params, x)
                mu = 1 - mu if neg else mu
                ax.plot(x, mu, color="0.3", lw=0.8)
                ax.fill_between(x, 0, np.minimum(mu, ante["mu"]), color="tab:orange" if r.fired else "0.85",
                                lw=0)
            ax.axvline(e.x_used[j], color="tab:red", lw=0.8)
        for q, o in enumerate(spec.outputs):
            ax = axes[i][n_in + q]
            oe = e.outputs[q]
            if mamdani and oe.implied is not None and o.name in r.consequents:
                k = [t.name for t in o.terms].index(r.consequents[o.name])
                y = oe.grid
                ax.plot(y, term_membership(o.terms[k].type, o.terms[k].params, y), color="0.3", lw=0.8)
                ax.fill_between(y, 0, oe.implied[r.index - 1], color="tab:blue", lw=0)
            elif o.name in r.consequents:
                share = r.value_share.get(o.name)
                ax.bar([0], [r.strength], width=0.6, color="tab:blue")
                ax.set_xlim(-1, 1)
                ax.text(0.5, 0.5, f"{r.consequents[o.name]}  w={r.strength:.3g}"
                        + ("" if share is None else f"  share {share:.3g}"), transform=ax.transAxes,
                        ha="center", va="center", fontsize=6)
        axes[i][0].set_ylabel(f"{r.index}", rotation=0, ha="right", va="center")
    for j in range(n_in + n_out):
        ax = axes[-1][j]
        if j < n_in:
            v = spec.inputs[j]
            ax.set_frame_on(False)
            ax.tick_params(bottom=False, labelbottom=False)
            ax.text(0.5, 0.5, f"{v.name} = {e.x[j]:.4g}", transform=ax.transAxes, ha="center", va="center")
            continue
        oe = e.outputs[j - n_in]
        if oe.aggregated is not None:
            ax.fill_between(oe.grid, 0, oe.aggregated, color="tab:blue", lw=0)
            ax.set_xlim(oe.grid[0], oe.grid[-1])
        ax.axvline(oe.value, color="tab:red", lw=1.2)
        ax.set_xlabel(f"{oe.name} = {oe.value:.4g}")
    for row in axes:
        for ax in row:
            ax.set_ylim(0, 1.05)
            ax.set_yticks([])
            ax.grid(False)
            ax.tick_params(labelsize=6)
    for j in range(n_in):
        axes[-2][j].tick_params(labelbottom=True)
    for j, v in enumerate(spec.inputs + spec.outputs):
        axes[0][j].set_title(v.name)
    shown = "" if len(rules) == len(e.rules) else f" ({len(rules)} strongest of {len(e.rules)} rules)"
    fig.suptitle(f"FIS {spec.name}: rules at "
                 + ", ".join(f"{v.name} = {xv:.4g}" for v, xv in zip(spec.inputs, e.x)) + shown, fontsize=8)
    fig.tight_layout(h_pad=0.1, w_pad=0.3)
    return fig


__all__ = ["rule_viewer_figure"]
