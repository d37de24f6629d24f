"""Mission state machine (thesis fig 4.3), batched: each of N runs has its own mode in an int array.

    ARM --arm_time--> TRACK --cov ok for cov_hold--> APPROACH --near and slow--> LAND --touchdown--> LANDED
                        ^                               |  lost track above commit_alt       |
                        +------ ABORT (climb) <---------+-------------------------------------+
    TRACK longer than seek_timeout, more than max_retries aborts, or t > t_max  -->  FAILED

``TRACK`` is the thesis's concurrent container of ``SEEK`` (waypoint flight to the rover's reported position at
the search altitude, handled by the flight controller; once the filter tracks the pad the waypoint is the
filter's estimate of the pad) and ``COV_MONITOR`` (which ends TRACK once the filter is
tracking and the Frobenius norm of its position covariance stays below ``cov_enter`` for ``cov_hold`` s), as in
smach's Concurrence; we log it as one mode. ``APPROACH.LAND`` is the two modes APPROACH (FLC/PID centre the
vehicle at ``approach_alt`` above the pad) and LAND (descend, still centring; the motors are cut when the estimated
height above the pad is below ``cutoff``). The track counts as lost when no vision or tag measurement has arrived
for ``lost_timeout`` s or the covariance norm exceeds ``cov_abort``; below ``commit_alt`` (estimated) the vehicle
keeps landing blind, because close to the pad both the blob and the tag are expected to leave the image.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

ARM, TRACK, APPROACH, LAND, ABORT, LANDED, FAILED = range(7)
MODE_NAMES = ("ARM", "TRACK", "APPROACH", "LAND", "ABORT", "LANDED", "FAILED")
TERMINAL = (LANDED, FAILED)


@dataclass(frozen=True)
class MissionParams:
    """Thresholds and timings (s, m, m^2, m/s)."""

    arm_time: float = 1.0
    search_alt: float = 6.0       # m above ground, TRACK/ABORT altitude
    wp_gain: float = 0.8          # 1/s, waypoint flight: v = wp_gain * position error, capped at wp_speed
    wp_speed: float = 2.0         # m/s
    cov_enter: float = 0.01       # m^2, COV_MONITOR threshold
    cov_hold: float = 0.5         # s
    seek_timeout: float = 40.0    # s in TRACK
    approach_alt: float = 1.5     # m above the pad
    prox_xy: float = 0.1          # m, APPROACH -> LAND when the estimated horizontal offset is below this
    prox_v: float = 0.25          # m/s, ... and the estimated relative speed below this
    land_target: float = -0.2     # m above the pad, LAND reference (below the deck so the sink does not stall)
    cutoff: float = 0.25          # m, estimated camera height above the pad at which the motors are cut
    lost_timeout: float = 1.0     # s without a measurement -> lost track
    cov_abort: float = 0.25       # m^2
    commit_alt: float = 0.6       # m, no abort below this estimated height
    max_retries: int = 3
    t_max: float = 90.0


class MissionState(NamedTuple):
    """mode (N,) int8, t_enter (N,) s time the mode was entered, cov_since (N,) s (-1 = cov not ok),
    retries (N,) int aborts so far."""

    mode: np.ndarray
    t_enter: np.ndarray
    cov_since: np.ndarray
    retries: np.ndarray


class MissionObs(NamedTuple):
    """What the state machine reads each control step (all (N,)): tracked (filter initialised and a measurement
    within lost_timeout), cov (m^2), offset_xy (m) estimated horizontal distance to the pad, speed (m/s) estimated
    relative speed, height (m) estimated height above the pad, alt (m) altitude above ground (flight controller)."""

    tracked: np.ndarray
    cov: np.ndarray
    offset_xy: np.ndarray
    speed: np.ndarray
    height: np.ndarray
    alt: np.ndarray


def initial_mission(n: int) -> MissionState:
    return MissionState(np.full(n, ARM, dtype=np.int8), np.zeros(n), np.full(n, -1.0), np.zeros(n, dtype=np.int64))


def step(mp: MissionParams, ms: MissionState, obs: MissionObs, t: float) -> MissionState:
    """One control step of the state machine at time ``t``. Pure: returns a new state."""
    mode = ms.mode
    since = t - ms.t_enter
    new = mode.copy()

    new[(mode == ARM) & (since >= mp.arm_time)] = TRACK

    cov_ok = obs.tracked & (obs.cov < mp.cov_enter)
    cov_since = np.where(cov_ok, np.where(ms.cov_since < 0, t, ms.cov_since), -1.0)
    in_track = mode == TRACK
    new[in_track & cov_ok & (t - cov_since >= mp.cov_hold)] = APPROACH
    new[in_track & (since > mp.seek_timeout)] = FAILED

    lost = ~obs.tracked | (obs.cov > mp.cov_abort)
    flying = (mode == APPROACH) | (mode == LAND)
    abort = flying & lost & (obs.height > mp.commit_alt)
    near = (obs.offset_xy < mp.prox_xy) & (obs.speed < mp.prox_v)
    new[(mode == APPROACH) & ~abort & near] = LAND
    new[abort] = ABORT

    retries = ms.retries + abort
    climbed = (mode == ABORT) & (obs.alt >= mp.search_alt - 0.2)
    new[climbed] = np.where(ms.retries[climbed] > mp.max_retries, FAILED, TRACK)

    live = (new != LANDED) & (new != FAILED)
    new[live & (t > mp.t_max)] = FAILED
    changed = new != mode
    return MissionState(new, np.where(changed, t, ms.t_enter), np.where(changed, -1.0, cov_since), retries)


def touchdown(ms: MissionState, mask: np.ndarray, t: float) -> MissionState:
    """Mark runs in ``mask (N,)`` as LANDED at time ``t``."""
    mode = np.where(mask, LANDED, ms.mode).astype(np.int8)
    return MissionState(mode, np.where(mask, t, ms.t_enter), ms.cov_since, ms.retries)


def sequence(log: np.ndarray) -> list[str]:
    """Mode names in the order visited, consecutive repeats merged: ``log (T,)`` int -> e.g. ['ARM', 'TRACK', ...]."""
    log = np.asarray(log)
    if log.size == 0:
        return []
    keep = np.r_[True, log[1:] != log[:-1]]
    return [MODE_NAMES[int(m)] for m in log[keep]]
