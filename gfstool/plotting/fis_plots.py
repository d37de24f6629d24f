"""FIS figures: membership-function partitions (one spec, or before/after tuning) and control surfaces."""

from __future__ import annotations

from typing import Sequence

import numpy as np

from gfstool.fis.compiled import compile_fis
from gfstool.fis.evaluate import evaluate
from gfstool.fis.membership import term_membership
from gfstool.plotting.style import COLUMN_W, WIDE_W, pyplot
from gfstool.spec.fis import FisSpec, VariableSpec


def _mf_curves(var: VariableSpec, n: int = 801):
    lo, hi = var.range
    x = np.linspace(lo, hi, n)
    curves = []
    for t in var.terms:
        if t.type == "linear":
            continue  # a function of the inputs, no curve over this variable
        if t.type == "function":  # a formula: drawn when it reads only its own variable x
            from gfstool.errors import SpecError
            from gfstool.expr import compile_expr

            try:
                e = compile_expr(t.formula, ["x"])
            except SpecError:  # it reads other inputs: no curve over this variable alone
                continue
            curves.append((t.name, np.broadcast_to(e({"x": x}), x.shape)))
            continue
        if t.type == "constant":  # a Sugeno singleton: a unit spike at c
            curves.append((t.name, np.where(np.abs(x - t.params[0]) <= 0.5 * (hi - lo) / (n - 1), 1.0, 0.0)))
            continue
        curves.append((t.name, term_membership(t.type, t.params, x)))
    return x, curves


def plot_partition(ax, var: VariableSpec, unit: str = "", style: str = "-", label_terms: bool = True,
                   color_offset: int = 0, suffix: str = ""):
    """Draw one variable's MFs on ``ax``."""
    x, curves = _mf_curves(var)
    colors = pyplot().rcParams["axes.prop_cycle"].by_key()["color"]
    for i, (name, mu) in enumerate(curves):
        ax.plot(x, mu, style, color=colors[(i + color_offset) % len(colors)],
                label=(name + suffix) if label_terms else None)
    ax.set_xlim(*var.range)
    lo_mu = min([0.0] + [float(np.nanmin(mu)) for _, mu in curves])  # dsigmoid may dip below 0
    ax.set_ylim(min(-0.02, lo_mu - 0.02), 1.05)
    ax.set_xlabel(f"{var.name}" + (f" ({unit})" if unit else ""))
    ax.set_ylabel("membership")


def partitions_figure(specs: Sequence[FisSpec], labels: Sequence[str] = (), units: dict[str, str] | None = None,
                      zoom: dict[str, tuple[float, float]] | None = None):
    """One row per variable; several specs (e.g. hand-tuned and GA-tuned) side by side in columns.

    ``zoom`` maps a variable name to an x range to show (e.g. the terminal phase of x2)."""
    plt = pyplot()
    units = units or {}
    variables = [v.name for v in specs[0].inputs + specs[0].outputs]
    ncol = len(specs)
    fig, axes = plt.subplots(len(variables), ncol, figsize=(COLUMN_W * ncol, 1.6 * len(variables)), squeeze=False)
    for c, spec in enumerate(specs):
        by_name = {v.name: v for v in spec.inputs + spec.outputs}
        for r, name in enumerate(variables):
            ax = axes[r][c]
            plot_partition(ax, by_name[name], units.get(name, ""))
            if zoom and name in zoom:
                ax.set_xlim(*zoom[name])
            if labels:
                ax.set_title(f"{name}: {labels[c]}")
            ax.legend(loc="center right", frameon=False)
    fig.tight_layout()
    return fig


def surface_figure(spec: FisSpec, units: dict[str, str] | None = None, output: int = 0, n: int = 121,
                   ranges: dict[str, tuple[float, float]] | None = None):
    """Control surface of a two-input FIS (contour map with colour bar); one-input FIS: the curve."""
    plt = pyplot()
    units = units or {}
    c = compile_fis(spec)
    out = spec.outputs[output]
    if c.n_in == 1:
        v = spec.inputs[0]
        lo, hi = (ranges or {}).get(v.name, v.range)
        x = np.linspace(lo, hi, 801)
        y = evaluate(c, None, x[:, None])[:, output]
        fig, ax = plt.subplots(figsize=(COLUMN_W, 2.4))
        ax.plot(x, y)
        ax.set_xlabel(v.name + (f" ({units[v.name]})" if v.name in units else ""))
        ax.set_ylabel(out.name + (f" ({units[out.name]})" if out.name in units else ""))
        fig.tight_layout()
        return fig
    if c.n_in != 2:
        raise ValueError("a control surface is drawn for one- or two-input FISs")
    a, b = spec.inputs
    alo, ahi = (ranges or {}).get(a.name, a.range)
    blo, bhi = (ranges or {}).get(b.name, b.range)
    xa, xb = np.meshgrid(np.linspace(alo, ahi, n), np.linspace(blo, bhi, n), indexing="ij")
    y = evaluate(c, None, np.stack([xa.ravel(), xb.ravel()], axis=-1))[:, output].reshape(xa.shape)
    fig, ax = plt.subplots(figsize=(COLUMN_W + 0.6, 2.8))
    # levels strictly around the data: an automatic top level equal to the maximum leaves a saturated region
    # (F exactly 1.0, or 1 ulp above it) unfilled, a white stripe in the colour map
    lo, hi = float(y.min()), float(y.max())
    pad = 1e-9 * max(hi - lo, abs(hi), 1.0)
    cs = ax.contourf(xa, xb, y, levels=np.linspace(lo - pad, hi + pad, 22), cmap="RdBu_r")
    cb = fig.colorbar(cs, ax=ax)
    cb.set_label(out.name + (f" ({units[out.name]})" if out.name in units else ""))
    ax.set_xlabel(a.name + (f" ({units[a.name]})" if a.name in units else ""))
    ax.set_ylabel(b.name + (f" ({units[b.name]})" if b.name in units else ""))
    ax.grid(False)
    fig.tight_layout()
    return fig


__all__ = ["partitions_figure", "surface_figure", "plot_partition", "WIDE_W"]
