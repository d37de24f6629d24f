"""Landing controllers: the PID baseline and the four FLCs (x, y, z, yaw) of thesis section 4.3.

Both map per-axis error ``e (N, 4)`` and error rate ``de (N, 4)`` (axes x, y, z, yaw) to setpoints
``u (N, 4) = (vx, vy, vz, yaw rate)`` (m/s, rad/s). Sign convention: ``e`` is the vehicle's position relative to
its reference (x, y: vehicle minus pad, world axes; z: height above the pad minus the mode's reference height;
yaw: vehicle yaw minus pad heading), so positive error calls for negative velocity. Table 4.1 reads this way:
error N and rate N give output P.

PID (thesis 4.3.1): ``u = -(kp e + ki int(e) + kd de)`` on x and y, gains (2.1, 0.015, 0.2) for the static pad and
(1.8, 0.012, 0.02) for the moving pad; PD on the sink (z) and yaw.

FLC (4.3.3): per axis, inputs ``e k_e`` and ``de k_de`` clipped to [-1, 1], five triangles N, SN, Z, SP, P on
each, output ``u = k_u y`` with y in [-1, 1] from five output triangles; rules = table 4.1; Mamdani min-max,
centroid on a 201-point grid (the exact centroid is ~10x slower on batches). Default triangles are the thesis author's (irols ``configs/x_fis.yaml``): inputs
N (-1, -1, 0), SN (-1, -0.25, 0), Z (-0.5, 0, 0.5), SP (0, 0.25, 1), P (0, 1, 1); output the same with SN/SP
peaks at -/+0.125. The tunable vector theta (per axis: k_e, k_de, k_u, then the 15 points of the error, rate and
output triangles) is laid out by ``THETA_NAMES`` (4 x 48 = 192 values); ``decode_theta`` repairs each triangle
(sort, clip to [-1, 1]) so any vector in ``theta_bounds()`` is a valid controller.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import lru_cache
from typing import Any, NamedTuple

import numpy as np

from gfstool.errors import SimulationError, SpecError
from gfstool.fis import FisParams, compile_fis, evaluate
from gfstool.spec.base import validate
from gfstool.spec.fis import FisSpec

AXES = ("x", "y", "z", "yaw")
LABELS = ("N", "SN", "Z", "SP", "P")
#: Table 4.1: rows error rate N..P, columns error N..P, entries output-term index (0 = N .. 4 = P)
RULE_TABLE = np.array([
    [4, 4, 3, 3, 2],
    [4, 3, 3, 2, 1],
    [3, 3, 2, 1, 1],
    [3, 2, 1, 1, 0],
    [2, 1, 1, 0, 0],
])
IN_MFS = np.array([[-1, -1, 0], [-1, -0.25, 0], [-0.5, 0, 0.5], [0, 0.25, 1], [0, 1, 1]], dtype=float)
OUT_MFS = np.array([[-1, -1, 0], [-1, -0.125, 0], [-0.5, 0, 0.5], [0, 0.125, 1], [0, 1, 1]], dtype=float)
#: default scaling factors per axis: k_e (1/m, 1/rad), k_de (s/m, s/rad), k_u (m/s, rad/s)
SCALES = np.array([[1.0, 1.0, 1.5], [1.0, 1.0, 1.5], [1.0, 1.0, 1.0], [0.5, 1.0, 0.5]])
N_AXIS = 3 + 45
N_THETA = 4 * N_AXIS
THETA_NAMES = tuple(
    f"{ax}.{name}"
    for ax in AXES
    for name in (["k_e", "k_de", "k_u"]
                 + [f"{var}.{lab}.{pt}" for var in ("e", "de", "u") for lab in LABELS for pt in "abc"])
)


def theta_bounds() -> tuple[np.ndarray, np.ndarray]:
    """Lower and upper bounds (N_THETA,) for the GA: scales in [0.05, 5] (k_u in [0.05, 3]), points in [-1, 1]."""
    lo = np.tile(np.r_[0.05, 0.05, 0.05, -np.ones(45)], 4)
    hi = np.tile(np.r_[5.0, 5.0, 3.0, np.ones(45)], 4)
    return lo, hi


def default_theta(scales: np.ndarray = SCALES) -> np.ndarray:
    """The hand-tuned FLC as a flat vector (N_THETA,)."""
    per_axis = [np.r_[scales[i], IN_MFS.ravel(), IN_MFS.ravel(), OUT_MFS.ravel()] for i in range(4)]
    return np.concatenate(per_axis)


class FlcParams(NamedTuple):
    """Decoded FLC parameters for P individuals: scales (P, 4, 3) = k_e, k_de, k_u per axis;
    e_mf, de_mf, u_mf (P, 4, 5, 3) triangle points per axis and term."""

    scales: np.ndarray
    e_mf: np.ndarray
    de_mf: np.ndarray
    u_mf: np.ndarray


def decode_theta(theta: np.ndarray) -> FlcParams:
    """theta (P, N_THETA) -> FlcParams, repairing triangles (points sorted, clipped to [-1, 1], width >= 1e-3)."""
    theta = np.atleast_2d(np.asarray(theta, dtype=float))
    if theta.shape[1] != N_THETA:
        raise SimulationError(f"FLC theta must have {N_THETA} values per row, got {theta.shape[1]}")
    if not np.all(np.isfinite(theta)):
        raise SimulationError("FLC theta contains NaN or inf")
    t = theta.reshape(theta.shape[0], 4, N_AXIS)
    scales = np.abs(t[:, :, :3])
    mfs = np.sort(np.clip(t[:, :, 3:].reshape(theta.shape[0], 4, 3, 5, 3), -1.0, 1.0), axis=-1)
    narrow = mfs[..., 2] - mfs[..., 0] < 1e-3
    if np.any(narrow):
        mid = np.clip(mfs[..., 1], -1 + 5e-4, 1 - 5e-4)
        mfs[..., 0] = np.where(narrow, np.minimum(mfs[..., 0], mid - 5e-4), mfs[..., 0])
        mfs[..., 2] = np.where(narrow, np.maximum(mfs[..., 2], mid + 5e-4), mfs[..., 2])
    return FlcParams(scales, mfs[:, :, 0], mfs[:, :, 1], mfs[:, :, 2])


def axis_fis_spec() -> FisSpec:
    """One axis's FLC as a FisSpec (normalised universes, table 4.1 as a rule grid over (error, rate))."""
    def var(name, mfs):
        return {"name": name, "range": [-1.0, 1.0],
                "terms": [{"name": lab, "tri": [float(v) for v in p]} for lab, p in zip(LABELS, mfs)]}
    # grid cell 5 i + j = (error term i, rate term j); the table is indexed [rate][error]
    grid = [LABELS[RULE_TABLE[j, i]] for i in range(5) for j in range(5)]
    return FisSpec.model_validate({
        "name": "landing_axis", "type": "mamdani", "and": "min", "or": "max", "implication": "min",
        "aggregation": "max", "defuzzification": "centroid", "exact_centroid": False, "resolution": 201,
        "inputs": [var("error", IN_MFS), var("rate", IN_MFS)], "outputs": [var("u", OUT_MFS)],
        "rules": {"grid": grid},
    })


@lru_cache(maxsize=1)
def _compiled():
    return compile_fis(axis_fis_spec())


def fis_rows(e_mf: np.ndarray, de_mf: np.ndarray, u_mf: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The axis FIS's parameter rows of triangles ``*_mf (..., 5, 3)``: ``in_params (..., 10, 4)`` (error
    terms, then rate terms) and ``out_params (..., 5, 4)``, laid out as ``compile_fis(axis_fis_spec())``."""
    lead = np.shape(e_mf)[:-2]
    in_p = np.zeros(lead + (10, 4))
    in_p[..., :5, :3] = e_mf
    in_p[..., 5:, :3] = de_mf
    out_p = np.zeros(lead + (5, 4))
    out_p[..., :3] = u_mf
    return in_p, out_p


def axis_fis():
    """The compiled axis FIS (``axis_fis_spec``), compiled once."""
    return _compiled()


def fis_eval(e_mf: np.ndarray, de_mf: np.ndarray, u_mf: np.ndarray, x: np.ndarray) -> np.ndarray:
    """The one call into the FIS engine. ``*_mf (Q, 5, 3)`` triangles of Q controllers, ``x (Q, B, 2)``
    normalised (error, rate) -> ``y (Q, B)`` in [-1, 1]."""
    c = _compiled()
    Q = x.shape[0]
    in_p, out_p = fis_rows(e_mf, de_mf, u_mf)
    cons = np.broadcast_to(c.cons, (Q,) + c.cons.shape)
    return evaluate(c, FisParams(in_p, out_p, cons), x)[..., 0]


def flc(params: FlcParams, e: np.ndarray, de: np.ndarray) -> np.ndarray:
    """Four FLCs for P individuals on S runs each: ``e, de (P, S, 4)`` -> ``u (P, S, 4)``."""
    P, S, _ = e.shape
    k = params.scales  # (P, 4, 3)
    xn = np.stack([e * k[:, None, :, 0], de * k[:, None, :, 1]], axis=-1)  # (P, S, 4, 2)
    xq = xn.transpose(0, 2, 1, 3).reshape(P * 4, S, 2)
    y = fis_eval(params.e_mf.reshape(P * 4, 5, 3), params.de_mf.reshape(P * 4, 5, 3),
                 params.u_mf.reshape(P * 4, 5, 3), xq)
    return y.reshape(P, 4, S).transpose(0, 2, 1) * k[:, None, :, 2]


@dataclass(frozen=True)
class PidParams:
    """PID gains (kp, ki, kd) per axis x, y, z, yaw for the static and the moving pad, and output limits."""

    static: tuple = ((2.1, 0.015, 0.2), (2.1, 0.015, 0.2), (0.8, 0.0, 0.1), (0.8, 0.0, 0.05))
    moving: tuple = ((1.8, 0.012, 0.02), (1.8, 0.012, 0.02), (0.8, 0.0, 0.1), (0.8, 0.0, 0.05))
    u_max: tuple = (3.0, 3.0, 1.0, 1.0)
    i_max: float = 2.0            # m s, integrator clamp
    estimate: str = "raw"         # raw: latest vision/tag measurement (as in the thesis's PID runs) | filter

    def gains(self, moving: bool) -> np.ndarray:
        """(4, 3) gains for one scenario kind."""
        return np.array(self.moving if moving else self.static, dtype=float)


def pid(gains: np.ndarray, e: np.ndarray, ie: np.ndarray, de: np.ndarray, u_max: np.ndarray) -> np.ndarray:
    """``u = -(kp e + ki ie + kd de)`` clipped to ``u_max (4,)``; gains (..., 4, 3) broadcast against e (..., 4)."""
    u = -(gains[..., 0] * e + gains[..., 1] * ie + gains[..., 2] * de)
    return np.clip(u, -u_max, u_max)


@dataclass(frozen=True)
class FuzzyParams:
    """The hand-tuned FLC: theta (N_THETA,) (defaults from ``default_theta``) and output limits."""

    theta: np.ndarray = field(default_factory=default_theta)
    u_max: tuple = (3.0, 3.0, 1.0, 1.0)
    estimate: str = "filter"      # filter (thesis: FLC + Kalman filter) | raw


# ------------------------------------------------------------------------------------- FIS <-> theta
#: best.fis holds one FIS (the thesis notation), the x/y axis FLC in physical units: the scaling factors folded
#: into the universes (error in [-1/k_e, 1/k_e] m, rate in [-1/k_de, 1/k_de] m/s, u in [-k_u, k_u] m/s), the
#: same controller exactly; its header holds the full 4-axis theta (``theta_header``).


def theta_to_fis(theta: np.ndarray, axis: str = "x", name: str = "landing_xy") -> FisSpec:
    """One axis of an FLC theta as a FIS in physical units (scales folded into the universes and points)."""
    p = decode_theta(np.asarray(theta, dtype=float)[None])
    a = AXES.index(axis)
    k_e, k_de, k_u = (float(v) for v in p.scales[0, a])
    data = axis_fis_spec().model_dump(by_alias=True)
    data["name"] = name
    for var, mf, k in ((data["inputs"][0], p.e_mf[0, a], 1.0 / k_e), (data["inputs"][1], p.de_mf[0, a], 1.0 / k_de),
                       (data["outputs"][0], p.u_mf[0, a], k_u)):
        var["range"] = [-k, k]
        for t, pts in zip(var["terms"], mf):
            t["type"], t["params"] = "tri", [float(v) * k for v in pts]
    return validate(FisSpec, data)


def fis_to_axis(fis: FisSpec) -> np.ndarray:
    """Inverse of ``theta_to_fis``: a 2-input (error, rate), 1-output FIS with 5 triangles per variable and
    symmetric universes -> one axis block (N_AXIS,) = k_e, k_de, k_u, 45 normalised points."""
    if len(fis.inputs) != 2 or len(fis.outputs) != 1:
        raise SpecError(f"FIS {fis.name!r}: a landing FLC axis has 2 inputs (error, rate) and 1 output, got "
                        f"{len(fis.inputs)} and {len(fis.outputs)}")
    out = [0.0, 0.0, 0.0]
    pts = []
    for j, var in enumerate(list(fis.inputs) + list(fis.outputs)):
        lo, hi = var.range
        if not np.isclose(lo, -hi) or hi <= 0:
            raise SpecError(f"FIS {fis.name!r}: variable {var.name!r} needs a symmetric range [-a, a], got {[lo, hi]}")
        if len(var.terms) != 5 or any(t.type != "tri" for t in var.terms):
            raise SpecError(f"FIS {fis.name!r}: variable {var.name!r} needs 5 triangles ({', '.join(LABELS)})")
        out[j] = 1.0 / hi if j < 2 else hi
        pts += [float(v) / hi for t in var.terms for v in t.params]
    return np.array(out + pts)


def theta_header(theta: np.ndarray) -> dict[str, Any]:
    th = np.asarray(theta, dtype=float).reshape(4, N_AXIS)
    return {"landing_theta": [float(v) for v in th.ravel()],
            "landing_scales": {ax: {"k_e": float(th[i, 0]), "k_de": float(th[i, 1]), "k_u": float(th[i, 2])}
                               for i, ax in enumerate(AXES)},
            "landing_note": "best.fis is the x/y axis FLC in physical units; landing_theta is the full 4-axis FLC"}
