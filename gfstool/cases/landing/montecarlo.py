"""Monte Carlo metrics of seeded landings: per scenario kind, success rate, landing offset (mean and 95th
percentile), time to land, control effort, track losses and aborts.

Definitions (per controller and scenario kind, over its N seeded runs):
- ``success_rate``: fraction of runs whose vehicle centre touched down within the pad radius;
- ``offset_mean``, ``offset_p95``: horizontal distance (m) of the vehicle centre from the pad centre at
  touchdown, over the runs that touched down (on or off the pad; runs that never touched down -- FAILED --
  have no offset and show in ``success_rate`` and ``landed``); p95 is numpy's linear-interpolation percentile;
- ``time_to_land``: mean touchdown time (s from arming) over the runs that touched down;
- ``effort``: mean integral of |v_sp|^2 over APPROACH and LAND (m^2/s);
- ``track_losses``, ``aborts``: mean counts per run; ``runs``, ``landed``: counts.
"""

from __future__ import annotations

from typing import Sequence

import numpy as np

from gfstool.cases.landing.sim import LandingConfig, simulate

STATS = ("success_rate", "offset_mean", "offset_p95", "time_to_land", "effort", "track_losses", "aborts",
         "runs", "landed")


def scenario_list(kinds: Sequence[str], seeds: Sequence[int]) -> list[tuple[str, int]]:
    """Kind-major list of (kind, seed) scenarios."""
    return [(k, int(s)) for k in kinds for s in seeds]


def kind_stats(metrics: dict, cols: np.ndarray) -> dict[str, np.ndarray]:
    """Statistics (P,) of the runs in columns ``cols`` of the (P, S) metric arrays."""
    m = {k: np.asarray(v)[:, cols] for k, v in metrics.items()}
    landed = m["landed"]
    off = np.where(landed, m["offset"], np.nan)
    tt = np.where(landed, m["time"], np.nan)
    P = landed.shape[0]
    any_l = landed.any(1)
    with np.errstate(invalid="ignore"):
        o_mean = np.full(P, np.nan)
        o_p95 = np.full(P, np.nan)
        t_mean = np.full(P, np.nan)
        if any_l.any():
            o_mean[any_l] = np.nanmean(off[any_l], 1)
            o_p95[any_l] = np.nanpercentile(off[any_l], 95, axis=1)
            t_mean[any_l] = np.nanmean(tt[any_l], 1)
    return {
        "success_rate": m["success"].mean(1), "offset_mean": o_mean, "offset_p95": o_p95, "time_to_land": t_mean,
        "effort": m["effort"].mean(1), "track_losses": m["track_losses"].mean(1), "aborts": m["aborts"].mean(1),
        "runs": np.full(P, cols.size), "landed": landed.sum(1),
    }


def by_kind(metrics: dict, scenarios: Sequence[tuple[str, int]]) -> dict[str, dict[str, np.ndarray]]:
    """{kind: kind_stats} for a result over ``scenarios``."""
    kinds = list(dict.fromkeys(k for k, _ in scenarios))
    arr = np.array([k for k, _ in scenarios])
    return {k: kind_stats(metrics, np.nonzero(arr == k)[0]) for k in kinds}


def monte_carlo(cfg: LandingConfig, controller: str, kinds: Sequence[str], seeds: Sequence[int],
                theta: np.ndarray | None = None, backend: str = "fast") -> dict[str, dict[str, float]]:
    """One controller (``theta (N_THETA,)`` for 'fuzzy', default the hand-tuned FLC) on every (kind, seed):
    ``{kind: {stat: value}}`` (see the module docstring)."""
    scen = scenario_list(kinds, seeds)
    res = simulate(cfg, controller, scen, theta=theta, backend=backend)
    return scalar_stats(res.metrics, scen)


def scalar_stats(metrics: dict, scenarios: Sequence[tuple[str, int]], p: int = 0) -> dict[str, dict[str, float]]:
    """``{kind: {stat: value}}`` of individual ``p`` of a result over ``scenarios`` (undefined values: None)."""
    return {k: {s: _scalar(v[p]) for s, v in st.items()} for k, st in by_kind(metrics, scenarios).items()}


def _scalar(v):
    v = v.item() if hasattr(v, "item") else v
    if isinstance(v, float) and not np.isfinite(v):
        return None
    return v


__all__ = ["STATS", "scenario_list", "kind_stats", "by_kind", "monte_carlo", "scalar_stats"]
