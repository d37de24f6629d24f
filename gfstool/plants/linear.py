"""Linear SISO plants: spec (tf or ss) -> exact zero-order-hold discretization -> batched state update.

The plant is built once with python-control (``control.tf``/``control.ss``, ``control.c2d(..., method='zoh')``)
at the control step ``dt``; the input is held constant over each step (the controller's sample-and-hold), so
between samples the discrete model is exact, not an integrator approximation. Several named conditions form
the scenario axis ``S``; their state dimensions are padded with zeros to a common ``n`` (padded states have
zero dynamics, input and output, so they stay 0 and do not change y).

Actuator limits (optional, per condition) act on the plant input: first the rate limit ``|u_k - u_{k-1}| <=
rate_limit * dt`` then the saturation ``lo <= u <= hi``.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Literal

import numpy as np
from pydantic import Field, field_validator, model_validator

from gfstool.errors import SimulationError, SpecError
from gfstool.spec.base import StrictModel

if TYPE_CHECKING:
    import control


class TfSpec(StrictModel):
    """Transfer function ``num(s) / den(s)``, coefficients in descending powers of s."""

    num: list[float] = Field(min_length=1)
    den: list[float] = Field(min_length=1)

    @model_validator(mode="after")
    def _proper(self) -> TfSpec:
        den = np.trim_zeros(np.asarray(self.den, dtype=float), "f")
        num = np.trim_zeros(np.asarray(self.num, dtype=float), "f")
        if den.size == 0:
            raise ValueError("den must have a nonzero coefficient")
        if not (np.isfinite(self.num).all() and np.isfinite(self.den).all()):
            raise ValueError("coefficients must be finite")
        if num.size > den.size:
            raise ValueError(f"improper transfer function: degree {num.size - 1} numerator over degree {den.size - 1}")
        return self


class SsSpec(StrictModel):
    """State space ``x' = A x + B u, y = C x + D u`` with one input and one output."""

    A: list[list[float]]
    B: list[list[float]]
    C: list[list[float]]
    D: list[list[float]] = [[0.0]]

    @model_validator(mode="after")
    def _shapes(self) -> SsSpec:
        try:
            a, b, c, d = (np.asarray(m, dtype=float) for m in (self.A, self.B, self.C, self.D))
        except ValueError as exc:  # ragged rows
            raise ValueError(f"matrices must be rectangular: {exc}") from None
        n = a.shape[0] if a.ndim == 2 else -1
        if a.ndim != 2 or a.shape != (n, n) or n < 1:
            raise ValueError(f"A must be square n x n, got shape {a.shape}")
        if b.shape != (n, 1):
            raise ValueError(f"B must be {n} x 1 (one input), got shape {b.shape}")
        if c.shape != (1, n):
            raise ValueError(f"C must be 1 x {n} (one output), got shape {c.shape}")
        if d.shape != (1, 1):
            raise ValueError(f"D must be 1 x 1, got shape {d.shape}")
        if not all(np.isfinite(m).all() for m in (a, b, c, d)):
            raise ValueError("matrices must be finite")
        return self


class LinearPlantSpec(StrictModel):
    """One linear condition. Exactly one of ``tf``/``ss``. Units: input and output in the plant's own units."""

    type: Literal["linear"] = "linear"
    description: str = ""
    tf: TfSpec | None = None
    ss: SsSpec | None = None
    saturation: tuple[float, float] | None = None
    rate_limit: float | None = Field(default=None, gt=0)

    @model_validator(mode="after")
    def _one_form(self) -> LinearPlantSpec:
        if (self.tf is None) == (self.ss is None):
            raise ValueError("give exactly one of 'tf' or 'ss'")
        return self

    @field_validator("saturation")
    @classmethod
    def _sat(cls, v: tuple[float, float] | None) -> tuple[float, float] | None:
        if v is not None and not v[0] < v[1]:
            raise ValueError(f"saturation must be [lo, hi] with lo < hi, got {list(v)}")
        return v

    def continuous(self) -> control.StateSpace:
        """The continuous-time state-space model."""
        import control  # python-control (with scipy and matplotlib) only when a plant is built

        if self.tf is not None:
            return control.ss(control.tf(self.tf.num, self.tf.den))
        if self.ss is None:  # unreachable after validation; kept for model_construct() callers
            raise SpecError("linear plant has neither 'tf' nor 'ss'")
        return control.ss(self.ss.A, self.ss.B, self.ss.C, self.ss.D)


@dataclass(frozen=True, eq=False)
class LinearPlant:
    """Discrete ZOH plants for ``S`` conditions, padded to ``n`` states.

    ``Ad (S, n, n)``, ``Bd (S, n)``, ``Cd (S, n)``, ``Dd (S,)``; ``order (S,)`` true state dimension;
    ``u_lo``, ``u_hi``, ``rate`` ``(S,)`` actuator limits (+-inf when absent); ``dt`` in s.
    """

    names: tuple[str, ...]
    dt: float
    Ad: np.ndarray
    Bd: np.ndarray
    Cd: np.ndarray
    Dd: np.ndarray
    order: np.ndarray
    u_lo: np.ndarray
    u_hi: np.ndarray
    rate: np.ndarray
    dc_gain: np.ndarray  # (S,) continuous DC gain (inf/nan for a pole at 0)

    @property
    def n_states(self) -> int:
        return int(self.Ad.shape[-1])

    @property
    def n_conditions(self) -> int:
        return len(self.names)

    @property
    def strictly_proper(self) -> bool:
        return bool(np.all(self.Dd == 0))

    @property
    def limited(self) -> bool:
        """Whether any condition has a saturation or rate limit."""
        return bool(np.isfinite(self.u_lo).any() or np.isfinite(self.u_hi).any() or np.isfinite(self.rate).any())

    def initial_state(self, P: int) -> np.ndarray:
        """Zero state ``(P, S, n)``."""
        return np.zeros((P, self.n_conditions, self.n_states))

    def output(self, x: np.ndarray) -> np.ndarray:
        """``y = Cd x`` for ``x (P, S, n)`` -> ``(P, S)``; the measurement before the input (needs D = 0)."""
        return np.einsum("sn,psn->ps", self.Cd, x)

    def step(self, x: np.ndarray, u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """One step: ``x (P, S, n)``, applied input ``u (P, S)`` -> ``(x_next (P, S, n), y (P, S))``.

        ``y = Cd x + Dd u`` is the output at the current sample, ``x_next = Ad x + Bd u``.
        """
        y = self.output(x) + self.Dd * u
        x_next = np.einsum("snm,psm->psn", self.Ad, x) + self.Bd * u[..., None]
        return x_next, y

    def actuate(self, u_cmd: np.ndarray, u_prev: np.ndarray) -> np.ndarray:
        """Applied input from the command ``u_cmd (P, S)`` and the previous applied input: rate limit, then
        saturation. A no-op copy for unlimited plants."""
        du = self.rate * self.dt
        u = np.clip(u_cmd, u_prev - du, u_prev + du) if np.isfinite(self.rate).any() else u_cmd
        return np.clip(u, self.u_lo, self.u_hi)

    def select(self, names: Sequence[str]) -> LinearPlant:
        """The sub-plant of the named conditions, in the given order (padding kept)."""
        idx = []
        for nm in names:
            if nm not in self.names:
                raise SimulationError(f"unknown condition {nm!r}; known: {', '.join(self.names)}")
            idx.append(self.names.index(nm))
        ix = np.asarray(idx, dtype=int)
        return LinearPlant(
            tuple(names), self.dt, self.Ad[ix], self.Bd[ix], self.Cd[ix], self.Dd[ix], self.order[ix],
            self.u_lo[ix], self.u_hi[ix], self.rate[ix], self.dc_gain[ix],
        )


def _freeze(*arrays: np.ndarray) -> None:
    for a in arrays:
        a.setflags(write=False)


def compile_linear(conditions: Mapping[str, LinearPlantSpec], dt: float) -> LinearPlant:
    """Discretize every condition with ``control.c2d(sys, dt, method='zoh')`` and stack them on axis S."""
    import control

    if not conditions:
        raise SpecError("a linear plant needs at least one condition")
    if not (math.isfinite(dt) and dt > 0):
        raise SpecError(f"control step dt must be a positive number, got {dt}")
    discs = []
    for name, spec in conditions.items():
        sysc = spec.continuous()
        if sysc.nstates == 0:
            raise SpecError(f"condition {name!r}: a static gain has no state; add dynamics")
        discs.append((sysc, control.c2d(sysc, dt, method="zoh")))
    S = len(discs)
    n = max(d.nstates for _, d in discs)
    Ad = np.zeros((S, n, n))
    Bd = np.zeros((S, n))
    Cd = np.zeros((S, n))
    Dd = np.zeros(S)
    order = np.zeros(S, dtype=int)
    dcg = np.zeros(S)
    for s, (sysc, d) in enumerate(discs):
        k = d.nstates
        Ad[s, :k, :k] = d.A
        Bd[s, :k] = np.asarray(d.B)[:, 0]
        Cd[s, :k] = np.asarray(d.C)[0, :]
        Dd[s] = float(np.asarray(d.D)[0, 0])
        order[s] = k
        with np.errstate(divide="ignore", invalid="ignore"):
            dcg[s] = float(np.real(np.asarray(sysc.dcgain())))
    specs = list(conditions.values())
    u_lo = np.array([sp.saturation[0] if sp.saturation else -np.inf for sp in specs])
    u_hi = np.array([sp.saturation[1] if sp.saturation else np.inf for sp in specs])
    rate = np.array([sp.rate_limit if sp.rate_limit else np.inf for sp in specs])
    _freeze(Ad, Bd, Cd, Dd, order, u_lo, u_hi, rate, dcg)
    return LinearPlant(tuple(conditions), float(dt), Ad, Bd, Cd, Dd, order, u_lo, u_hi, rate, dcg)


def continuous_poles(spec: LinearPlantSpec) -> np.ndarray:
    """Poles of the continuous model, sorted by real part (largest first)."""
    p = np.asarray(spec.continuous().poles())
    return p[np.argsort(-p.real, kind="stable")]


def interpolate_tf(base: LinearPlantSpec, toward: LinearPlantSpec, d: float, description: str = "") -> LinearPlantSpec:
    """The plant whose transfer-function coefficients are ``base + d (toward - base)``.

    For the F-4 conditions this is linear in the stability derivatives: C_m_alpha and C_m_q enter only the
    pitching-moment row of the longitudinal equations, and a determinant is linear in any one row, so every
    numerator and denominator coefficient is affine in them. ``d = 1`` is ``toward`` (the 50 % degraded
    case), ``d = 2`` is 100 % less C_m_alpha and C_m_q, ``d < 0`` is a stiffer aircraft. Both plants must be
    ``tf`` plants with coefficient lists of equal lengths (pad with leading zeros otherwise).
    """
    if base.tf is None or toward.tf is None:
        raise SpecError("interpolation needs two tf plants")
    out = {}
    for key in ("num", "den"):
        a = np.asarray(getattr(base.tf, key), dtype=float)
        b = np.asarray(getattr(toward.tf, key), dtype=float)
        n = max(a.size, b.size)
        a = np.concatenate([np.zeros(n - a.size), a])
        b = np.concatenate([np.zeros(n - b.size), b])
        out[key] = [float(v) for v in a + float(d) * (b - a)]
    return LinearPlantSpec(type="linear", description=description, tf=TfSpec(**out),
                           saturation=base.saturation, rate_limit=base.rate_limit)
