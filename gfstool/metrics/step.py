"""Batched step-response metrics with exactly ``control.step_info``'s definitions.

Every function works on traces ``y (..., T)`` sampled at ``t (T,)`` (seconds) and returns arrays of shape
``(...)``; there is no Python loop over traces. Definitions (``control/timeresp.py``, python-control 0.10):

- ``FV`` (steady-state value): ``final_value`` if given, else the last sample ``y[..., -1]``.
- ``Tr``: time of the first sample with ``sgn(FV) (y - 0.9 FV) >= 0`` minus the time of the first sample with
  ``sgn(FV) (y - 0.1 FV) >= 0``.
- ``Ts``: ``t[k + 1]`` where ``k`` is the last sample with ``|y / FV - 1| >= 0.02`` (``t[0]`` if none).
- ``Tp`` / ``Mp``: time and value of the first sample of largest ``|y|`` (``Mp = |y[peak]|``, the "Peak").
- ``overshoot`` (percent): ``100 |(max(sgn(FV) y) - |FV|) / FV|`` when positive, else 0.
- ``undershoot`` (percent): ``-100 y_min / FV`` when the most opposite sample has the opposite sign, else 0.

Extensions (ours): with the error ``e = ref - y`` and trapezoidal integration over ``t``,
``IAE = int |e| dt``, ``ISE = int e^2 dt``, ``ITAE = int t |e| dt``; the control effort ``effort = int |u| dt``
and the control energy ``energy = int u^2 dt`` (both only when ``u`` is given; NaN otherwise).

Failure policy (ours; ``step_info`` returns NaN or raises IndexError instead):
- a *diverged* trace (any non-finite sample, ``|y| > bound`` anywhere, or flagged by the caller) gets +inf for
  every metric except ``FV`` and ``Mp``/``Tp`` which are also +inf; ``diverged`` is True;
- a *degenerate* trace (``FV == 0``, or ``FV`` given and the trace never reaches 90 % of it, or never settles
  inside the band before the end) gets +inf for the metric that is undefined (``Tr``, ``Ts``, ``overshoot``).
"""

from __future__ import annotations

from dataclasses import dataclass, fields

import numpy as np

from gfstool.errors import SimulationError

METRIC_NAMES = (
    "Ts", "Tr", "Tp", "Mp", "FV", "overshoot", "undershoot", "iae", "ise", "itae", "effort", "energy",
)


@dataclass(frozen=True)
class StepMetrics:
    """Step metrics, each an array of the traces' leading shape ``(...)``. Times in s, values in y's units."""

    Ts: np.ndarray
    Tr: np.ndarray
    Tp: np.ndarray
    Mp: np.ndarray
    FV: np.ndarray
    overshoot: np.ndarray  # percent of FV
    undershoot: np.ndarray  # percent of FV
    iae: np.ndarray
    ise: np.ndarray
    itae: np.ndarray
    effort: np.ndarray  # int |u| dt
    energy: np.ndarray  # int u^2 dt
    diverged: np.ndarray  # bool

    @property
    def overshoot_frac(self) -> np.ndarray:
        """Overshoot as a fraction of FV (``Mp/FV - 1`` for a positive step), as the author's C cost uses it."""
        return self.overshoot / 100.0

    def get(self, name: str) -> np.ndarray:
        """Metric by name (any field, or ``overshoot_frac``)."""
        if name == "overshoot_frac":
            return self.overshoot_frac
        if name not in METRIC_NAMES:
            raise SimulationError(f"unknown metric {name!r}; known: {', '.join(METRIC_NAMES + ('overshoot_frac',))}")
        return getattr(self, name)

    def as_dict(self) -> dict[str, np.ndarray]:
        """All metrics (plus ``overshoot_frac``) by name."""
        out = {f.name: getattr(self, f.name) for f in fields(self)}
        out["overshoot_frac"] = self.overshoot_frac
        return out

    def index(self, idx) -> StepMetrics:
        """The metrics of a sub-batch, e.g. ``m.index((0, 1))`` for individual 0, condition 1."""
        return StepMetrics(**{f.name: np.asarray(getattr(self, f.name)[idx]) for f in fields(self)})


def _first_true(mask: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Index of the first True along the last axis, and whether there is one."""
    return np.argmax(mask, axis=-1), mask.any(axis=-1)


def _trapz(f: np.ndarray, t: np.ndarray) -> np.ndarray:
    dt = np.diff(t)
    return np.sum(0.5 * (f[..., 1:] + f[..., :-1]) * dt, axis=-1)


def step_metrics(
    y: np.ndarray,
    t: np.ndarray,
    *,
    ref: float = 1.0,
    u: np.ndarray | None = None,
    final_value: float | np.ndarray | None = None,
    settling_threshold: float = 0.02,
    rise_limits: tuple[float, float] = (0.1, 0.9),
    diverged: np.ndarray | None = None,
    bound: float | None = None,
) -> StepMetrics:
    """Metrics of step responses ``y (..., T)`` at times ``t (T,)`` for a step of amplitude ``ref``.

    ``u (..., T)`` is the actuator input (for effort/energy). ``final_value`` (scalar or ``(...)``) overrides the
    last-sample steady-state value, like ``step_info(final_output=...)``. ``diverged (...)`` bool marks traces
    the simulator already knows have diverged; ``bound`` marks traces with ``|y| > bound`` as diverged.
    """
    y = np.asarray(y, dtype=float)
    t = np.asarray(t, dtype=float)
    if y.ndim < 1 or t.ndim != 1 or y.shape[-1] != t.shape[0]:
        raise SimulationError(f"step_metrics: y {y.shape} and t {t.shape} must share the last axis")
    if t.shape[0] < 2:
        raise SimulationError("step_metrics: need at least two samples")
    lead = y.shape[:-1]

    finite = np.isfinite(y).all(axis=-1)
    div = ~finite
    if diverged is not None:
        div = div | np.broadcast_to(np.asarray(diverged, dtype=bool), lead)
    # Work on a sanitized copy so diverged traces cannot poison the vectorized arithmetic.
    ys = np.where(np.isfinite(y), y, 0.0)
    if bound is not None:
        div = div | (np.abs(ys) > bound).any(axis=-1)

    if final_value is None:
        fv = ys[..., -1]
    else:
        fv = np.broadcast_to(np.asarray(final_value, dtype=float), lead).copy()
    fv_ok = np.isfinite(fv) & (fv != 0)
    fv_safe = np.where(fv_ok, fv, 1.0)
    sgn = np.sign(fv_safe)[..., None]
    fvb = fv_safe[..., None]

    # Rise time.
    lo_idx, lo_found = _first_true(sgn * (ys - rise_limits[0] * fvb) >= 0)
    hi_idx, hi_found = _first_true(sgn * (ys - rise_limits[1] * fvb) >= 0)
    tr = np.where(lo_found & hi_found & fv_ok, t[hi_idx] - t[lo_idx], np.inf)

    # Settling time: one past the last sample outside the band.
    outside = np.abs(ys / fvb - 1.0) >= settling_threshold
    rev_idx, any_out = _first_true(outside[..., ::-1])
    settled = np.where(any_out, t.shape[0] - rev_idx, 0)
    ts = np.where((settled < t.shape[0]) & fv_ok, t[np.minimum(settled, t.shape[0] - 1)], np.inf)

    # Overshoot and undershoot (percent of FV).
    y_os = (sgn * ys).max(axis=-1)
    dy_os = np.abs(y_os) - np.abs(fv_safe)
    overshoot = np.where(dy_os > 0, np.abs(100.0 * dy_os / fv_safe), 0.0)
    overshoot = np.where(fv_ok, overshoot, np.inf)
    us_idx = np.argmin(sgn * ys, axis=-1)
    y_us = np.take_along_axis(ys, us_idx[..., None], axis=-1)[..., 0]
    undershoot = np.where(sgn[..., 0] * y_us < 0, -100.0 * y_us / fv_safe, 0.0)
    undershoot = np.where(fv_ok, undershoot, np.inf)

    # Peak.
    pk_idx = np.argmax(np.abs(ys), axis=-1)
    mp = np.abs(np.take_along_axis(ys, pk_idx[..., None], axis=-1)[..., 0])
    tp = t[pk_idx]

    # Integral criteria.
    err = ref - ys
    with np.errstate(over="ignore", invalid="ignore"):  # a diverged trace is inf (and reported as diverged)
        iae = _trapz(np.abs(err), t)
        ise = _trapz(err * err, t)
        itae = _trapz(t * np.abs(err), t)
    if u is not None:
        u = np.asarray(u, dtype=float)
        if u.shape != y.shape:
            raise SimulationError(f"step_metrics: u {u.shape} must have y's shape {y.shape}")
        u_fin = np.isfinite(u).all(axis=-1)
        div = div | ~u_fin
        us = np.where(np.isfinite(u), u, 0.0)
        effort = _trapz(np.abs(us), t)
        energy = _trapz(us * us, t)
    else:
        effort = np.full(lead, np.nan)
        energy = np.full(lead, np.nan)

    def kill(a: np.ndarray) -> np.ndarray:
        return np.where(div, np.inf, a)

    return StepMetrics(
        Ts=kill(ts), Tr=kill(tr), Tp=kill(tp), Mp=kill(mp), FV=kill(np.where(np.isfinite(fv), fv, np.inf)),
        overshoot=kill(overshoot), undershoot=kill(undershoot),
        iae=kill(iae), ise=kill(ise), itae=kill(itae), effort=kill(effort), energy=kill(energy),
        diverged=np.asarray(div),
    )
