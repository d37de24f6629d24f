"""Landing figures (thesis chapter 4) drawn from a recorded ``gfstool.cases.landing.sim.LandingResult``.

- ``offset_height_figure``: normed horizontal offset from the pad centre and height above the pad over time, the
  mission modes shaded behind (figs 4.7, 4.8 for PID and 4.12, 4.13 for the FLC, static and moving pad).
- ``descent_profile_figure``: horizontal offset against height above the pad, one line per run and controller.
- ``top_view_figure``: vehicle and pad paths seen from above (world x east, y north).
- ``estimate_figure``: the filter's estimate of the pad position relative to the vehicle against the truth, with the
  vision and tag measurements, and the covariance norm (fig 4.9).
- ``mode_timeline_figure``: the state machine (fig 4.3) over time, one Gantt-like row per run.
- ``landing_figures``: all of the above for ``{controller: result}``, saved with ``style.save``.

Every function needs a result simulated with ``record=True``. Runs are addressed as (p, s): parameter set p, scenario
s (``result.scenarios[s]`` is ``(kind, seed)``). A run's samples are drawn up to the first control step in a
terminal mode (LANDED or FAILED); the touchdown marker is at the result's ``time``/``offset`` metrics (the motor cut
and free fall are extrapolated between control steps, so it can lie slightly after the last sample).

Relative position convention (docs/landing.md): ``r = p_pad - p_vehicle`` (m, world axes); height above the pad is
``-r_z``. Lines carry a gid ("offset_true", "height_est", "vehicle_path", ...) so tests and users can find them.
"""

from __future__ import annotations

import os
from typing import Iterable, Mapping, Sequence

import numpy as np

from gfstool.errors import GfsError
from gfstool.plotting.style import COLUMN_W, WIDE_W, pyplot, save

#: mode code -> (name, colour); codes as in gfstool.cases.landing.mission
MODES = (
    ("ARM", "#9e9e9e"),
    ("TRACK", "#4c72b0"),
    ("APPROACH", "#dd8452"),
    ("LAND", "#55a868"),
    ("ABORT", "#c44e52"),
    ("LANDED", "#2f4f2f"),
    ("FAILED", "#000000"),
)
TERMINAL = (5, 6)

#: controller key -> (label, colour)
CONTROLLERS = {"pid": ("PID", "#1f77b4"), "fuzzy": ("FLC", "#d62728")}
TRUTH_C, EST_C, VIS_C, TAG_C = "#000000", "#d62728", "#7f7f7f", "#1f77b4"

_TRAJ_KEYS = ("p_vehicle", "p_pad", "r_est", "r_true", "vision", "tag", "cov")


class PlotError(GfsError, ValueError):
    """A landing figure was asked for data the result does not hold."""


def _label(controller: str) -> str:
    return CONTROLLERS.get(controller, (controller, None))[0]


def _color(controller: str, i: int = 0) -> str:
    c = CONTROLLERS.get(controller, (None, None))[1]
    return c or pyplot().rcParams["axes.prop_cycle"].by_key()["color"][(i + 2) % 10]


def _check(result, p: int | None = None, s: int | None = None, keys: Iterable[str] = _TRAJ_KEYS) -> None:
    if getattr(result, "traj", None) is None:
        raise PlotError("landing figures need trajectories: simulate(..., record=True)")
    missing = [k for k in keys if k not in result.traj]
    if missing:
        raise PlotError(f"the landing result has no trajectory array(s) {', '.join(missing)}")
    _, P, S = result.mode_log.shape
    if p is not None and not 0 <= p < P:
        raise PlotError(f"parameter set p={p} out of range: the result has P={P}")
    if s is not None and not 0 <= s < S:
        raise PlotError(f"scenario s={s} out of range: the result has S={S}")


def run_length(result, p: int = 0, s: int = 0) -> int:
    """Number of control steps of run (p, s) up to and including its first terminal mode (all if none)."""
    term = np.isin(result.mode_log[:, p, s], TERMINAL)
    return int(np.argmax(term)) + 1 if term.any() else int(result.mode_log.shape[0])


def run_series(result, p: int = 0, s: int = 0) -> dict[str, np.ndarray]:
    """Run (p, s)'s drawn series, cut at ``run_length``: t (s), offset / height (true, m), offset_est / height_est
    (filter, m, NaN before it is initialised), and the raw trajectory arrays under their own names."""
    _check(result, p, s)
    n = run_length(result, p, s)
    tr = {k: np.asarray(v[:n, p, s]) for k, v in result.traj.items()}
    r, re = tr["r_true"], tr["r_est"]
    out = dict(tr)
    out.update(
        t=np.asarray(result.t_control[:n], float),
        mode=np.asarray(result.mode_log[:n, p, s]),
        offset=np.hypot(r[:, 0], r[:, 1]),
        height=-r[:, 2],
        offset_est=np.hypot(re[:, 0], re[:, 1]),
        height_est=-re[:, 2],
    )
    return out


def mode_segments(t: np.ndarray, mode: np.ndarray, dt: float | None = None) -> list[tuple[int, float, float]]:
    """``[(mode, t_start, t_end), ...]``: maximal runs of equal mode; each sample holds until the next one (the
    last for ``dt``, default the sampling step)."""
    t = np.asarray(t, float)
    mode = np.asarray(mode)
    if t.size == 0:
        return []
    if dt is None:
        dt = float(t[1] - t[0]) if t.size > 1 else 0.05
    change = np.flatnonzero(np.diff(mode)) + 1
    starts = np.concatenate([[0], change])
    ends = np.concatenate([change, [t.size]])
    t_end = np.append(t, t[-1] + dt)
    return [(int(mode[a]), float(t[a]), float(t_end[b])) for a, b in zip(starts, ends)]


def _shade_modes(ax, t, mode) -> None:
    for m, a, b in mode_segments(t, mode):
        if m in TERMINAL:
            continue
        ax.axvspan(a, b, color=MODES[m][1], alpha=0.10, lw=0, zorder=0)


def _mode_handles():
    from matplotlib.patches import Patch

    return [Patch(facecolor=c, alpha=0.35 if i not in TERMINAL else 1.0, label=n) for i, (n, c) in enumerate(MODES)]


def _title(result, controller: str | None, p: int, s: int) -> str:
    kind, seed = result.scenarios[s]
    head = f"{_label(controller)}: " if controller else ""
    return f"{head}{kind} pad, seed {seed}" + (f", parameter set {p}" if result.mode_log.shape[1] > 1 else "")


def offset_height_figure(result, p: int = 0, s: int = 0, controller: str | None = None,
                         pad_radius: float | None = 0.255, estimate: bool = True):
    """Figs 4.7/4.8/4.12/4.13: two panels over time, horizontal offset ``|r_xy|`` (m) and height above the pad
    ``-r_z`` (m), truth solid and the filter's estimate dashed, mission modes shaded, touchdown marked."""
    d = run_series(result, p, s)
    m = result.metrics
    plt = pyplot()
    fig, (ax1, ax2) = plt.subplots(2, 1, sharex=True, figsize=(COLUMN_W, 3.4))
    t = d["t"]
    for ax in (ax1, ax2):
        _shade_modes(ax, t, d["mode"])
    ax1.plot(t, d["offset"], color=TRUTH_C, gid="offset_true", label="true")
    ax2.plot(t, d["height"], color=TRUTH_C, gid="height_true", label="true")
    if estimate:
        ax1.plot(t, d["offset_est"], "--", color=EST_C, lw=0.9, gid="offset_est", label="filter estimate")
        ax2.plot(t, d["height_est"], "--", color=EST_C, lw=0.9, gid="height_est", label="filter estimate")
    if pad_radius:
        ax1.axhline(pad_radius, color="0.4", lw=0.7, ls=":", gid="pad_radius", label="pad radius")
    if bool(m["landed"][p, s]):
        ax1.plot([m["time"][p, s]], [m["offset"][p, s]], marker="x", ms=6, mew=1.5, ls="none",
                 color=MODES[5][1] if bool(m["success"][p, s]) else MODES[4][1], gid="touchdown",
                 label=f"touchdown ({m['offset'][p, s] * 100:.1f} cm)")
    ax1.set_ylabel("horizontal offset (m)")
    ax2.set_ylabel("height above pad (m)")
    ax2.set_xlabel("time (s)")
    ax1.set_ylim(bottom=0.0)
    t_end = t[-1] + (t[1] - t[0] if t.size > 1 else 0.05)
    if bool(m["landed"][p, s]):
        t_end = max(t_end, float(m["time"][p, s]))
    ax1.set_xlim(t[0], t_end + 0.02 * (t_end - t[0]))
    ax1.set_title(_title(result, controller, p, s))
    h1, l1 = ax1.get_legend_handles_labels()
    seen = set(np.unique(d["mode"]).tolist())
    mh = [h for i, h in enumerate(_mode_handles()) if i in seen and i not in TERMINAL]
    ax1.legend(h1 + mh, l1 + [h.get_label() for h in mh], frameon=False, ncol=2, loc="upper right")
    fig.tight_layout()
    return fig


def _runs_of_kind(result, kind: str | None) -> list[int]:
    return [s for s, (k, _) in enumerate(result.scenarios) if kind is None or k == kind]


def descent_profile_figure(result_by_controller: Mapping[str, object], kinds: Sequence[str] | None = None,
                           p: int = 0, pad_radius: float | None = 0.255, phases: Sequence[int] = (2, 3)):
    """Horizontal offset (m) against height above the pad (m), from the first APPROACH/LAND step (``phases``,
    mode codes) to touchdown: one panel per scenario kind, one line per run, colour by controller."""
    _need(result_by_controller)
    if kinds is None:
        kinds = _kinds(result_by_controller)
    plt = pyplot()
    fig, axes = plt.subplots(1, len(kinds), sharey=True, squeeze=False,
                             figsize=(min(WIDE_W, COLUMN_W * max(1, len(kinds)) * 0.75 + 0.6), 2.6))
    for ax, kind in zip(axes[0], kinds):
        for i, (ctrl, res) in enumerate(result_by_controller.items()):
            _check(res, p)
            first = True
            for s in _runs_of_kind(res, kind):
                d = run_series(res, p, s)
                sel = np.isin(d["mode"], phases)
                if not sel.any():
                    continue
                a = int(np.argmax(sel))
                ax.plot(d["offset"][a:], d["height"][a:], color=_color(ctrl, i), lw=0.9, alpha=0.8,
                        gid=f"profile_{ctrl}_{s}", label=_label(ctrl) if first else None)
                first = False
        if pad_radius:
            ax.axvline(pad_radius, color="0.4", lw=0.7, ls=":", label="pad radius")
        ax.set_xlabel("horizontal offset (m)")
        ax.set_title(f"{kind} pad")
        ax.set_xlim(left=0.0)
        ax.legend(frameon=False)
    axes[0, 0].set_ylabel("height above pad (m)")
    fig.tight_layout()
    return fig


def top_view_figure(result, runs: Sequence[tuple[int, int]] | None = None, controller: str | None = None,
                    pad_radius: float = 0.255):
    """Top view (x east, y north, m, equal aspect): each run's vehicle path (solid) and pad path (dashed), the start
    (circle), and the pad outline and vehicle centre at the run's end (cross)."""
    _check(result)
    _, P, S = result.mode_log.shape
    runs = list(runs) if runs is not None else [(0, s) for s in range(S)]
    plt = pyplot()
    from matplotlib.patches import Circle

    fig, ax = plt.subplots(figsize=(COLUMN_W, COLUMN_W))
    colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for i, (p, s) in enumerate(runs):
        d = run_series(result, p, s)
        c = colors[i % len(colors)]
        kind, seed = result.scenarios[s]
        pv, pp = d["p_vehicle"], d["p_pad"]
        ax.plot(pv[:, 0], pv[:, 1], color=c, gid=f"vehicle_path_{p}_{s}", label=f"{kind} #{seed}")
        ax.plot(pp[:, 0], pp[:, 1], "--", color=c, lw=1.6, gid=f"pad_path_{p}_{s}")
        ax.plot(pv[0, 0], pv[0, 1], "o", color=c, ms=4, mfc="white")
        ax.plot(pv[-1, 0], pv[-1, 1], "x", color=c, ms=5)
        ax.add_patch(Circle((pp[-1, 0], pp[-1, 1]), pad_radius, fill=False, color=c, lw=0.8))
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("x east (m)")
    ax.set_ylabel("y north (m)")
    ax.set_title((f"{_label(controller)}: " if controller else "") + "vehicle and pad paths, top view")
    ax.plot([], [], "-", color="0.3", label="vehicle")
    ax.plot([], [], "--", color="0.3", lw=1.6, label="pad")
    ax.plot([], [], "o", color="0.3", mfc="white", ms=4, label="start")
    ax.plot([], [], "x", color="0.3", ms=5, label="end (pad outline)")
    ax.legend(frameon=False, fontsize=6, ncol=2, loc="best")
    fig.tight_layout()
    return fig


def estimate_figure(result, p: int = 0, s: int = 0, controller: str | None = None,
                    t_window: tuple[float, float] | None = None, cov_thresholds: Sequence[float] = (0.01, 0.25)):
    """Fig 4.9: x, y, z of the pad relative to the vehicle (m): truth, filter estimate, and the vision and tag
    measurements, plus the covariance norm (m^2, log scale) with the mission's thresholds.

    The measurements are drawn as values when the result records them (trajectory arrays ``z_vision`` and ``z_tag``,
    (T_c, P, S, 3), NaN where none); otherwise (the current simulator records only whether each sensor delivered at
    a control step) as tick marks at the steps where each sensor delivered."""
    _check(result, p, s)
    d = run_series(result, p, s)
    t = d["t"]
    sel = np.ones(t.size, bool) if t_window is None else (t >= t_window[0]) & (t <= t_window[1])
    if not sel.any():
        raise PlotError(f"time window {t_window} holds no sample of run ({p}, {s}) (t in [{t[0]}, {t[-1]}] s)")
    plt = pyplot()
    fig, axes = plt.subplots(5, 1, sharex=True, figsize=(COLUMN_W, 5.6),
                             gridspec_kw={"height_ratios": [1, 1, 1, 0.35, 0.8]})
    ts = t[sel]
    values = "z_vision" in d and "z_tag" in d
    for j, (ax, name) in enumerate(zip(axes[:3], "xyz")):
        _shade_modes(ax, ts, d["mode"][sel])
        ax.plot(ts, d["r_true"][sel, j], color=TRUTH_C, gid=f"r_true_{name}", label="truth")
        ax.plot(ts, d["r_est"][sel, j], "--", color=EST_C, lw=1.0, gid=f"r_est_{name}", label="filter")
        if values:
            for key, c, mk, lab in (("z_vision", VIS_C, ".", "vision"), ("z_tag", TAG_C, "+", "AprilTag")):
                ax.plot(ts, d[key][sel, j], mk, color=c, ms=3, ls="none", gid=f"{key}_{name}", label=lab)
        ax.set_ylabel(f"$r_{name}$ (m)")
    axes[0].legend(frameon=False, ncol=2, loc="best")
    ax = axes[3]
    for row, (key, c, lab) in enumerate((("tag", TAG_C, "tag"), ("vision", VIS_C, "vision"))):
        hit = d[key][sel]
        ax.plot(ts[hit], np.full(hit.sum(), row), "|", color=c, ms=5, mew=0.8, gid=f"{key}_delivered")
    ax.set_yticks([0, 1])
    ax.set_yticklabels(["tag", "vision"])
    ax.set_ylim(-0.6, 1.6)
    ax.grid(axis="y", visible=False)
    ax.set_ylabel("meas.", labelpad=2)
    ax = axes[4]
    _shade_modes(ax, ts, d["mode"][sel])
    ax.plot(ts, d["cov"][sel], color=EST_C, gid="cov", label="$\\|P_r\\|_F$")
    for th, lab in zip(cov_thresholds, ("enter", "abort")):
        ax.axhline(th, color="0.4", ls=":", lw=0.7, label=f"{lab} {th:g} m$^2$")
    if np.any(np.isfinite(d["cov"][sel]) & (d["cov"][sel] > 0)):
        ax.set_yscale("log")
    ax.set_ylabel("cov. norm (m$^2$)")
    ax.set_xlabel("time (s)")
    ax.legend(frameon=False, ncol=3, fontsize=6, loc="upper right")
    axes[0].set_title(_title(result, controller, p, s) + ": pad relative to vehicle")
    fig.tight_layout()
    return fig


def mode_timeline_figure(result_by_controller: Mapping[str, object], runs: Sequence[tuple[int, int]] | None = None):
    """The state machine over time: one row per run (controller, scenario), a bar coloured by mode; a LANDED or
    FAILED end is marked at the row's end."""
    _need(result_by_controller)
    rows = []
    for ctrl, res in result_by_controller.items():
        _check(res, keys=())
        _, P, S = res.mode_log.shape
        for p, s in (runs if runs is not None else [(0, s) for s in range(S)]):
            _check(res, p, s, keys=())
            n = run_length(res, p, s)
            kind, seed = res.scenarios[s]
            rows.append((f"{_label(ctrl)} {kind} #{seed}" + (f" p{p}" if P > 1 else ""),
                         mode_segments(res.t_control[:n], res.mode_log[:n, p, s])))
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(WIDE_W, 0.8 + 0.28 * len(rows)))
    for i, (_, segs) in enumerate(rows):
        y = len(rows) - 1 - i
        bars = [(a, b - a) for m, a, b in segs if m not in TERMINAL]
        cols = [MODES[m][1] for m, _, _ in segs if m not in TERMINAL]
        if bars:
            ax.broken_barh(bars, (y - 0.35, 0.7), facecolors=cols, gid=f"timeline_{i}")
        m, a, _ = segs[-1]
        if m in TERMINAL:
            ax.plot([a], [y], marker="v" if m == 5 else "X", color=MODES[m][1], ms=6, ls="none")
    ax.set_yticks(range(len(rows)))
    ax.set_yticklabels([r[0] for r in rows][::-1])
    ax.set_xlabel("time (s)")
    ax.set_title("Mission mode over time (fig 4.3 states)")
    ax.grid(axis="y", visible=False)
    from matplotlib.lines import Line2D

    handles = [h for i, h in enumerate(_mode_handles()) if i not in TERMINAL]
    for i in TERMINAL:
        handles.append(Line2D([], [], marker="v" if i == 5 else "X", color=MODES[i][1], ls="none", label=MODES[i][0]))
    ax.legend(handles=handles, frameon=False, ncol=len(handles), loc="lower center", bbox_to_anchor=(0.5, 1.08))
    ax.set_xlim(left=0.0)
    fig.tight_layout()
    return fig


def _need(result_by_controller) -> None:
    if not isinstance(result_by_controller, Mapping) or not result_by_controller:
        raise PlotError("landing figures need a non-empty {controller: LandingResult} mapping, "
                        f"got {type(result_by_controller).__name__}")


def _kinds(result_by_controller) -> list[str]:
    kinds: list[str] = []
    for res in result_by_controller.values():
        for k, _ in res.scenarios:
            if k not in kinds:
                kinds.append(k)
    return kinds


def landing_figures(result_by_controller: Mapping[str, object], out_dir: str | os.PathLike[str],
                    formats: Sequence[str] = ("png", "svg")) -> list[str]:
    """Write every landing figure for ``{controller: LandingResult}`` (results simulated with ``record=True``;
    controller keys 'pid' / 'fuzzy' get the labels PID / FLC, others their own name) to ``out_dir``; returns the
    paths written. Per controller and scenario kind, its first scenario of that kind (parameter set 0):
    ``landing_offset_<ctrl>_<kind>`` (figs 4.7, 4.8, 4.12, 4.13) and ``landing_estimate_<ctrl>_<kind>`` (fig 4.9);
    per controller ``landing_topview_<ctrl>``; and ``landing_descent`` and ``landing_modes`` over all."""
    _need(result_by_controller)
    formats = list(formats)
    if not formats:
        raise PlotError("landing_figures: no output format given")
    paths: list[str] = []
    for ctrl, res in result_by_controller.items():
        _check(res)
        done: set[str] = set()
        for s, (kind, _) in enumerate(res.scenarios):
            if kind in done:
                continue
            done.add(kind)
            paths += save(offset_height_figure(res, 0, s, controller=ctrl), out_dir, f"landing_offset_{ctrl}_{kind}",
                          formats)
            paths += save(estimate_figure(res, 0, s, controller=ctrl), out_dir, f"landing_estimate_{ctrl}_{kind}",
                          formats)
        paths += save(top_view_figure(res, controller=ctrl), out_dir, f"landing_topview_{ctrl}", formats)
    paths += save(descent_profile_figure(result_by_controller), out_dir, "landing_descent", formats)
    paths += save(mode_timeline_figure(result_by_controller), out_dir, "landing_modes", formats)
    return paths
