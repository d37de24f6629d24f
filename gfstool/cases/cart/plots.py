"""Two-cart figures (thesis figs 2.5-2.10) and the FIS control surface.

``case_figures(specs, runs, case, out_dir, run_dir, formats)`` draws the trajectories the case simulated
(``CartStudy.figure_runs``) and writes, for the hand-tuned FIS and (if given) a tuned one: ``cart_force``
(2.5 / 2.9: force vs time, overlaid), ``cart_positions`` (2.6, with the terminal phase zoomed),
``cart_history_best`` / ``cart_history_mean`` (2.7 / 2.8, from the run's history.csv), ``cart_partitions``
(2.10: MFs before and after tuning), ``cart_surface`` (F over (x2, v2), whole universe and the terminal region).
"""

from __future__ import annotations

import numpy as np

from gfstool.fis.membership import CODES, membership
from gfstool.plotting.fis_plots import surface_figure
from gfstool.plotting.history import run_history_figures
from gfstool.plotting.style import COLUMN_W, WIDE_W, pyplot, save
from gfstool.spec.fis import FisSpec

UNITS = {"x2": "m", "v2": "m/s", "F": "N"}
_STYLES = {"hand-tuned": dict(color="C0", lw=1.0), "GA-tuned": dict(color="C3", lw=1.0, ls="--")}


class _Styles(dict):
    """Line styles by label prefix ("hand-tuned (breach: stopped)" is drawn like "hand-tuned")."""

    def get(self, label, default=None):
        for k, v in _STYLES.items():
            if label.startswith(k):
                return v
        return default


STYLES = _Styles()


def force_figure(runs: dict[str, dict[str, np.ndarray]], t_max: float = 60.0):
    """Force vs time (fig 2.5; several controllers overlaid: fig 2.9), whole run to ``t_max`` and a zoom on
    the braking/damping phase."""
    plt = pyplot()
    fig, (ax, az) = plt.subplots(2, 1, figsize=(WIDE_W * 0.75, 3.8), gridspec_kw={"height_ratios": [1, 1]})
    for label, tr in runs.items():
        st = STYLES.get(label, {})
        ax.plot(tr["t"], tr["F"], label=label, drawstyle="default", **st)
        az.plot(tr["t"], tr["F"], label=label, **st)
    ax.set_xlim(0, t_max)
    ax.set_ylim(-1.1, 1.1)
    ax.set_ylabel("force F (N)")
    ax.set_title("Control force on cart 2")
    ax.legend(frameon=False, loc="lower left")
    t_rel = []
    for tr in runs.values():
        braking = np.flatnonzero(tr["F"] < -0.99)
        t_rel.append(float(tr["t"][braking[-1]]) if braking.size else 0.0)
    az.set_xlim(max(min(t_rel) - 2.0, 0.0), min(max(t_rel) + 15.0, t_max))
    az.set_ylim(-1.1, 1.1)
    az.set_xlabel("time t (s)")
    az.set_ylabel("force F (N)")
    az.set_title("End of braking and damping of the spring mode (zoom)")
    fig.tight_layout()
    return fig


def positions_figure(runs: dict[str, dict[str, np.ndarray]], L: float, band: float, t_max: float = 60.0):
    """Cart positions vs time (fig 2.6) and the terminal phase zoomed (distance to the wall, mm)."""
    plt = pyplot()
    fig, (ax, az) = plt.subplots(1, 2, figsize=(WIDE_W, 2.8))
    for label, tr in runs.items():
        st = dict(STYLES.get(label, {}))
        st.pop("ls", None)
        c = st.pop("color", None)
        ax.plot(tr["t"], tr["x1"], color=c, ls=":", label=f"x1 ({label})", **st)
        ax.plot(tr["t"], tr["x2"], color=c, ls="-", label=f"x2 ({label})", **st)
        az.plot(tr["t"], 1e3 * (tr["x1"] - L), color=c, ls=":", label=f"x1 ({label})", **st)
        az.plot(tr["t"], 1e3 * (tr["x2"] - L), color=c, ls="-", label=f"x2 ({label})", **st)
    ax.axhline(L, color="k", lw=0.8)
    ax.axhspan(L - band, L, color="0.85", lw=0, zorder=0)
    ax.set_xlim(0, t_max)
    ax.set_xlabel("time t (s)")
    ax.set_ylabel("position (m)")
    ax.set_title("Cart positions (wall at L)")
    ax.legend(frameon=False, loc="lower right")
    az.axhline(0.0, color="k", lw=0.8)
    t_in = min(float(tr["t"][np.argmax(tr["x2"] > L - band)]) for tr in runs.values())
    az.set_xlim(t_in, t_max)
    az.set_ylim(-1e3 * band * 1.05, 0.5)
    az.set_xlabel("time t (s)")
    az.set_ylabel("position - L (mm)")
    az.set_title("Terminal phase (within 1 m of the wall)")
    # inset: the last millimetres, scaled to where the runs end (a run may settle short of the wall)
    ends_mm = [1e3 * (float(tr["x2"][-1]) - L) for tr in runs.values()]
    past_mm = [1e3 * (float(max(tr["x1"].max(), tr["x2"].max())) - L) for tr in runs.values()]
    lo_mm = min(-2.0, 1.5 * min(ends_mm))
    hi_mm = max(0.5, 1.2 * max(past_mm))
    starts = [float(tr["t"][np.argmax(1e3 * (np.maximum(tr["x1"], tr["x2"]) - L) > lo_mm)]) for tr in runs.values()
              if (1e3 * (np.maximum(tr["x1"], tr["x2"]) - L) > lo_mm).any()]
    sub = az.inset_axes([0.45, 0.12, 0.5, 0.45])
    for label, tr in runs.items():
        st = dict(STYLES.get(label, {}))
        st.pop("ls", None)
        c = st.pop("color", None)
        sub.plot(tr["t"], 1e3 * (tr["x1"] - L), color=c, ls=":", lw=0.6)
        sub.plot(tr["t"], 1e3 * (tr["x2"] - L), color=c, ls="-", lw=0.8)
    sub.set_xlim((min(starts) - 1.0) if starts else t_in, t_max)
    sub.set_ylim(lo_mm, hi_mm)
    sub.axhline(0.0, color="k", lw=0.6)
    sub.tick_params(labelsize=6)
    sub.set_title(f"last {-lo_mm:.3g} mm", fontsize=6)
    fig.tight_layout()
    return fig


def _draw_partition(ax, var, xlim: tuple[float, float]):
    """The MFs of ``var`` on ``xlim``, sampled finely and at every breakpoint (so peaks are drawn exactly)."""
    lo, hi = xlim
    pts = [v for t in var.terms for v in t.params if lo <= v <= hi]
    x = np.unique(np.concatenate([np.linspace(lo, hi, 2001), pts]))
    for i, t in enumerate(var.terms):
        p = np.zeros(4)
        p[: len(t.params)] = t.params
        ax.plot(x, membership(CODES[t.type], p, x), color=f"C{i}", label=t.name)
    ax.set_xlim(lo, hi)
    ax.set_ylim(-0.02, 1.05)
    unit = UNITS.get(var.name, "")
    ax.set_xlabel(var.name + (f" ({unit})" if unit else ""))
    ax.set_ylabel("membership")


def partitions_figure(specs: dict[str, FisSpec], wall: float = 100.0):
    """MF partitions before and after tuning (fig 2.10): x2 (whole universe and the last metres), v2, F."""
    plt = pyplot()
    labels = list(specs)
    rows = [("x2", None, "x2: position"), ("x2", (wall - 1.5, wall + 1.0), "x2 near the wall"),
            ("x2", (44.0, 56.0), "x2 near the switch"), ("v2", (-2.5, 2.5), "v2: velocity"), ("F", None, "F: force")]
    fig, axes = plt.subplots(len(rows), len(labels), figsize=(COLUMN_W * len(labels), 1.45 * len(rows)),
                             squeeze=False)
    for c, label in enumerate(labels):
        by = {v.name: v for v in specs[label].inputs + specs[label].outputs}
        for r, (name, zoom, title) in enumerate(rows):
            ax = axes[r][c]
            _draw_partition(ax, by[name], zoom or tuple(by[name].range))
            ax.set_title(f"{title} ({label})")
            if c == len(labels) - 1:
                ax.legend(loc="center left", bbox_to_anchor=(1.0, 0.5), frameon=False, fontsize=7)
    fig.tight_layout()
    return fig


def case_figures(specs: dict[str, FisSpec], runs: dict[str, dict[str, np.ndarray]], case, out_dir: str,
                 run_dir: str | None = None, formats: tuple[str, ...] = ("png", "svg")) -> list[str]:
    """Figs 2.5-2.10 and the control surfaces from simulated trajectories: ``specs`` label -> FIS ("hand-tuned",
    "GA-tuned"), ``runs`` label -> trajectory columns (``CartStudy.figure_runs``), ``case`` the
    ``CartModel`` (wall, band, horizon); ``run_dir``'s history when it has one."""
    t_f = max(float(np.nanmax(tr["t"][np.abs(case.wall - tr["x2"]) > case.cost.band], initial=0.0))
              for tr in runs.values())
    t_max = min(float(case.sim.horizon(case.plant)), max(60.0, 1.8 * t_f))
    paths: list[str] = []
    paths += save(force_figure(runs, t_max), out_dir, "cart_force", formats)
    paths += save(positions_figure(runs, case.wall, case.cost.band, t_max), out_dir, "cart_positions", formats)
    paths += run_history_figures(run_dir, out_dir, "cost J", formats, prefix="cart_")
    paths += save(partitions_figure(specs, case.wall), out_dir, "cart_partitions", formats)
    for label, s in specs.items():
        tag = "hand" if label == "hand-tuned" else "tuned"
        fig = surface_figure(s, UNITS)
        fig.axes[0].set_title(f"Control surface ({label})")
        paths += save(fig, out_dir, f"cart_surface_{tag}", formats)
        fig = surface_figure(s, UNITS, ranges={"x2": (case.wall - 1.5, 101.0), "v2": (-1.0, 1.0)})
        fig.axes[0].set_title(f"Control surface near the wall ({label})")
        paths += save(fig, out_dir, f"cart_surface_{tag}_terminal", formats)
    return paths


__all__ = ["case_figures", "force_figure", "partitions_figure", "positions_figure"]
