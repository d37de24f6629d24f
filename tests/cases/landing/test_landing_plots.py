"""Landing figures: rendered to PNG/SVG with Agg, and the data drawn equals the result's arrays."""

from __future__ import annotations

import numpy as np
import pytest

from gfstool.cases.landing.sim import LandingConfig, simulate
from gfstool.cases.landing import plots as lp

SCEN = [("static", 0), ("moving", 0)]


@pytest.fixture(scope="module")
def results():
    cfg = LandingConfig()
    return {c: simulate(cfg, c, SCEN, record=True) for c in ("pid", "fuzzy")}


def _line(fig, gid):
    lines = [ln for ax in fig.axes for ln in ax.get_lines() if ln.get_gid() == gid]
    assert len(lines) == 1, f"expected one line with gid {gid!r}, found {len(lines)}"
    return lines[0]


def _close(fig):
    import matplotlib.pyplot as plt

    plt.close(fig)


def test_run_length_stops_at_first_terminal_mode(results):
    res = results["pid"]
    for s in range(len(SCEN)):
        n = lp.run_length(res, 0, s)
        modes = res.mode_log[:n, 0, s]
        assert modes[-1] in lp.TERMINAL
        assert not np.isin(modes[:-1], lp.TERMINAL).any()


def test_offset_height_lines_are_the_result_arrays(results):
    for ctrl, res in results.items():
        for s in range(len(SCEN)):
            fig = lp.offset_height_figure(res, 0, s, controller=ctrl)
            n = lp.run_length(res, 0, s)
            r = res.traj["r_true"][:n, 0, s]
            re = res.traj["r_est"][:n, 0, s]
            t = res.t_control[:n]
            off = _line(fig, "offset_true")
            np.testing.assert_array_equal(off.get_xdata(), t)
            np.testing.assert_array_equal(off.get_ydata(), np.hypot(r[:, 0], r[:, 1]))
            np.testing.assert_array_equal(_line(fig, "height_true").get_ydata(), -r[:, 2])
            np.testing.assert_array_equal(_line(fig, "offset_est").get_ydata(), np.hypot(re[:, 0], re[:, 1]))
            np.testing.assert_array_equal(_line(fig, "height_est").get_ydata(), -re[:, 2])
            td = _line(fig, "touchdown")
            assert td.get_xdata()[0] == res.metrics["time"][0, s]
            assert td.get_ydata()[0] == res.metrics["offset"][0, s]
            labels = [ax.get_ylabel() for ax in fig.axes] + [fig.axes[-1].get_xlabel()]
            assert all("(m)" in lab or "(s)" in lab for lab in labels), labels
            assert fig.axes[0].get_legend() is not None
            assert SCEN[s][0] in fig.axes[0].get_title() and lp._label(ctrl) in fig.axes[0].get_title()
            _close(fig)


def test_top_view_paths(results):
    res = results["fuzzy"]
    fig = lp.top_view_figure(res, controller="fuzzy")
    for s in range(len(SCEN)):
        n = lp.run_length(res, 0, s)
        v = _line(fig, f"vehicle_path_0_{s}")
        np.testing.assert_array_equal(v.get_xdata(), res.traj["p_vehicle"][:n, 0, s, 0])
        np.testing.assert_array_equal(v.get_ydata(), res.traj["p_vehicle"][:n, 0, s, 1])
        pad = _line(fig, f"pad_path_0_{s}")
        np.testing.assert_array_equal(pad.get_xdata(), res.traj["p_pad"][:n, 0, s, 0])
        np.testing.assert_array_equal(pad.get_ydata(), res.traj["p_pad"][:n, 0, s, 1])
    # the moving pad's path really moves, the static one does not
    n0, n1 = lp.run_length(res, 0, 0), lp.run_length(res, 0, 1)
    assert np.ptp(res.traj["p_pad"][:n1, 0, 1, 0]) + np.ptp(res.traj["p_pad"][:n1, 0, 1, 1]) > 0.1
    assert np.ptp(res.traj["p_pad"][:n0, 0, 0, :2]) == 0.0
    ax = fig.axes[0]
    assert ax.get_xlabel() == "x east (m)" and ax.get_ylabel() == "y north (m)"
    _close(fig)


def test_estimate_figure_truth_filter_and_measurements(results):
    res = results["fuzzy"]
    fig = lp.estimate_figure(res, 0, 1, controller="fuzzy")
    n = lp.run_length(res, 0, 1)
    for j, name in enumerate("xyz"):
        np.testing.assert_array_equal(_line(fig, f"r_true_{name}").get_ydata(), res.traj["r_true"][:n, 0, 1, j])
        np.testing.assert_array_equal(_line(fig, f"r_est_{name}").get_ydata(), res.traj["r_est"][:n, 0, 1, j])
        if "z_vision" in res.traj:
            np.testing.assert_array_equal(_line(fig, f"z_vision_{name}").get_ydata(),
                                          res.traj["z_vision"][:n, 0, 1, j])
            np.testing.assert_array_equal(_line(fig, f"z_tag_{name}").get_ydata(), res.traj["z_tag"][:n, 0, 1, j])
    for key in ("vision", "tag"):
        hits = _line(fig, f"{key}_delivered").get_xdata()
        np.testing.assert_array_equal(hits, res.t_control[:n][res.traj[key][:n, 0, 1]])
    assert len(_line(fig, "vision_delivered").get_xdata()) > 10  # the camera saw the pad
    np.testing.assert_array_equal(_line(fig, "cov").get_ydata(), res.traj["cov"][:n, 0, 1])
    _close(fig)
    fig = lp.estimate_figure(res, 0, 1, t_window=(5.0, 8.0))
    t = _line(fig, "r_true_x").get_xdata()
    assert t.min() >= 5.0 and t.max() <= 8.0 and t.size > 10
    _close(fig)
    with pytest.raises(lp.PlotError, match="time window"):
        lp.estimate_figure(res, 0, 1, t_window=(500.0, 600.0))


def test_mode_segments_and_timeline(results):
    t = np.arange(6) * 0.5
    segs = lp.mode_segments(t, np.array([0, 0, 1, 1, 1, 5]))
    assert segs == [(0, 0.0, 1.0), (1, 1.0, 2.5), (5, 2.5, 3.0)]
    fig = lp.mode_timeline_figure(results)
    ax = fig.axes[0]
    labels = [tl.get_text() for tl in ax.get_yticklabels()]
    assert labels == ["FLC moving #0", "FLC static #0", "PID moving #0", "PID static #0"]
    # first row (PID static): bars are the mode segments up to touchdown, coloured by mode
    res = results["pid"]
    n = lp.run_length(res, 0, 0)
    want = [(a, b - a) for m, a, b in lp.mode_segments(res.t_control[:n], res.mode_log[:n, 0, 0])
            if m not in lp.TERMINAL]
    bars = [c for c in ax.collections if c.get_gid() == "timeline_0"][0]
    got = [tuple(p.get_extents().bounds) for p in bars.get_paths()]
    np.testing.assert_allclose([g[0] for g in got], [w[0] for w in want])
    np.testing.assert_allclose([g[2] for g in got], [w[1] for w in want])
    assert ax.get_xlabel() == "time (s)"
    _close(fig)


def test_descent_profile_lines(results):
    fig = lp.descent_profile_figure(results)
    assert [ax.get_title() for ax in fig.axes] == ["static pad", "moving pad"]
    res = results["pid"]
    n = lp.run_length(res, 0, 1)
    modes = res.mode_log[:n, 0, 1]
    a = int(np.argmax(np.isin(modes, (2, 3))))
    r = res.traj["r_true"][:n, 0, 1]
    ln = _line(fig, "profile_pid_1")
    np.testing.assert_array_equal(ln.get_xdata(), np.hypot(r[a:, 0], r[a:, 1]))
    np.testing.assert_array_equal(ln.get_ydata(), -r[a:, 2])
    _close(fig)


def test_landing_figures_writes_nontrivial_files(results, tmp_path):
    paths = lp.landing_figures(results, tmp_path / "figs", ["png"])
    from gfstool.plotting.style import save

    paths += save(lp.mode_timeline_figure(results), tmp_path / "figs", "landing_modes", ["svg"])
    stems = {p.rsplit("/", 1)[1] for p in paths}
    expect = {f"landing_{w}_{c}_{k}.{f}" for w in ("offset", "estimate") for c in ("pid", "fuzzy")
              for k in ("static", "moving") for f in ("png",)}
    expect |= {f"landing_topview_{c}.png" for c in ("pid", "fuzzy")}
    expect |= {"landing_descent.png", "landing_modes.png", "landing_modes.svg"}
    assert stems == expect
    import matplotlib.image as mpimg

    for p in paths:
        data = open(p, "rb").read()
        assert len(data) > 5000, p
        if p.endswith(".png"):
            img = mpimg.imread(p)
            assert img.shape[0] > 200 and img.shape[1] > 200
            assert img[..., :3].std() > 0.05, f"{p} looks blank"
        else:
            assert b"<svg" in data[:2000]
    assert not list((tmp_path / "figs").glob(".*")), "temporary files left behind"


def test_errors_are_clear(results):
    res = results["pid"]
    bare = simulate(LandingConfig(), "pid", SCEN[:1])
    with pytest.raises(lp.PlotError, match="record=True"):
        lp.offset_height_figure(bare)
    with pytest.raises(lp.PlotError, match="scenario s=5 out of range"):
        lp.offset_height_figure(res, 0, 5)
    with pytest.raises(lp.PlotError, match="non-empty"):
        lp.landing_figures({}, "/tmp/unused", ["png"])
    with pytest.raises(lp.PlotError, match="no output format"):
        lp.landing_figures({"pid": res}, "/tmp/unused", [])
    from gfstool.errors import GfsError

    assert issubclass(lp.PlotError, GfsError)
