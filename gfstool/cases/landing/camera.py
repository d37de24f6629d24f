"""Sensors: downward pinhole camera with blob vision (eqs 4.1-4.9), AprilTag, and IMU. Batched over N.

Camera: pinhole, square pixels, principal point at the image centre ``(cx, cy) = ((W-1)/2, (H-1)/2)``, focal
length ``f = (W/2) / tan(hfov/2)`` in pixels (eq 4.2's scale m = 1 pixel per pixel unit). Column u runs along
camera x (= body forward), row v along camera y (= body right); the pixel (u, v) looks along
``(u - cx, v - cy, f)`` in the camera frame. The camera sits at the vehicle's centre.

Rendering: a pixel is set when its centre's ray hits the pad disc (the thesis's HSV threshold + dilation of a
yellow pad reduced to its result: a binary blob). ``render_disc`` builds the (N, H, W) image; ``disc_moments``
gives the same m00, m10, m01 without the image, row by row: for a row the set pixels are the integer columns
inside the roots of a quadratic (the pad's image is a conic), so its cost is O(N H) instead of O(N H W).
Tests check the two agree exactly.

Vision estimate: eq 4.1 moments -> centroid and equivalent diameter ``d_p = 2 sqrt(m00 / pi)`` -> eq 4.2
``d_z = d f / d_p`` -> eqs 4.3-4.4 ``d_x = d_z x_p / f``, ``d_y = d_z y_p / f`` -> eq 4.9
``P_r = R_body^inert R_cam^body P_i`` with the IMU's (noisy) attitude. Pixel noise is Gaussian noise on the
centroid and on ``d_p`` (std ``pixel_noise`` px), standing in for segmentation noise at the blob boundary.
The track is lost when the pad is partly outside the image (blob touches the border), too small
(``m00 < min_area`` px), not in front of the camera, or the frame drops (probability ``dropout``).

AprilTag: a square tag of side ``tag_size`` at the pad centre. It is detected when its centre is within
``tag_range`` m along the optical axis and its four corners are inside the image; the pose is the true relative
position in the camera frame plus noise ``tag_noise (1 + tag_noise_rel range)`` per axis, rotated to the world with
the IMU attitude; it also gives the relative yaw.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from gfstool.cases.landing.frames import cam_to_world, wrap_angle


@dataclass(frozen=True)
class CameraParams:
    """Camera and vision parameters. Defaults: the author's 640x480, f = 807 px camera at half resolution."""

    width: int = 320
    height: int = 240
    hfov: float = 0.7557          # rad, 2 atan(320 / 807) = 43.3 deg
    rate: float = 30.0            # Hz
    pixel_noise: float = 0.5      # px, std on centroid and on the equivalent diameter
    min_area: float = 30.0        # px, smaller blobs are not a detection
    dropout: float = 0.03         # probability that a frame yields no detection
    tag_range: float = 1.5        # m, the tag is only decoded closer than this (depth along the optical axis)
    tag_noise: float = 0.01       # m
    tag_noise_rel: float = 0.5    # 1/m, noise grows as tag_noise (1 + tag_noise_rel * range)
    tag_yaw_noise: float = 0.02   # rad

    @property
    def f(self) -> float:
        """Focal length in pixels."""
        return 0.5 * self.width / np.tan(0.5 * self.hfov)

    @property
    def cx(self) -> float:
        return 0.5 * (self.width - 1)

    @property
    def cy(self) -> float:
        return 0.5 * (self.height - 1)


@dataclass(frozen=True)
class ImuParams:
    """IMU noise: attitude (rad), yaw (rad), world acceleration (m/s^2) white noise and per-scenario bias, gyro."""

    att_noise: float = 0.0087
    yaw_noise: float = 0.017
    accel_noise: float = 0.15
    accel_bias: float = 0.03
    gyro_noise: float = 0.01


class DiscMoments(NamedTuple):
    """m00, m10, m01 (N,) in pixels; touches_border, in_front (N,) bool."""

    m00: np.ndarray
    m10: np.ndarray
    m01: np.ndarray
    touches_border: np.ndarray
    in_front: np.ndarray


def _in_front(c: np.ndarray, M: np.ndarray, pc: np.ndarray, radius: float) -> np.ndarray:
    n = M[:, :, 2]  # optical axis in the world
    depth = np.einsum("ni,ni->n", pc - c, n)
    return depth - radius * np.hypot(n[:, 0], n[:, 1]) > 1e-3


def render_disc(cp: CameraParams, c: np.ndarray, M: np.ndarray, pc: np.ndarray, radius: float) -> np.ndarray:
    """Binary image (N, H, W) of a horizontal disc of ``radius`` (m) centred at ``pc (N, 3)``, seen from a camera
    at ``c (N, 3)`` with camera->world rotation ``M (N, 3, 3)``. Pixels whose ray misses, or hits behind, are 0."""
    f = cp.f
    a = (np.arange(cp.width) - cp.cx) / f
    b = (np.arange(cp.height) - cp.cy) / f
    ray = np.stack(np.broadcast_arrays(a[None, :], b[:, None], np.ones((1, 1))), axis=-1)  # (H, W, 3)
    d = np.einsum("nij,hwj->nhwi", M, ray)
    h = (pc[:, 2] - c[:, 2])[:, None, None]
    with np.errstate(divide="ignore", invalid="ignore"):
        t = h / d[..., 2]
        hx = c[:, 0, None, None] + t * d[..., 0] - pc[:, 0, None, None]
        hy = c[:, 1, None, None] + t * d[..., 1] - pc[:, 1, None, None]
        img = (t > 0) & (hx * hx + hy * hy <= radius * radius)
    return img & _in_front(c, M, pc, radius)[:, None, None]


def image_moments(img: np.ndarray) -> np.ndarray:
    """Eq 4.1 on binary images (N, H, W): (N, 6) = m00, m10, m01, m20, m11, m02 with x = column, y = row."""
    I = img.astype(float)
    x = np.arange(img.shape[2], dtype=float)
    y = np.arange(img.shape[1], dtype=float)
    col = I.sum(axis=1)  # (N, W)
    row = I.sum(axis=2)  # (N, H)
    return np.stack([col.sum(1), col @ x, row @ y, col @ (x * x), np.einsum("nhw,h,w->n", I, y, x), row @ (y * y)],
                    axis=1)


def touches_border(img: np.ndarray) -> np.ndarray:
    """Whether any set pixel lies on the image border: (N, H, W) -> (N,)."""
    return img[:, 0, :].any(1) | img[:, -1, :].any(1) | img[:, :, 0].any(1) | img[:, :, -1].any(1)


def disc_moments(cp: CameraParams, c: np.ndarray, M: np.ndarray, pc: np.ndarray, radius: float) -> DiscMoments:
    """``image_moments(render_disc(...))[:, :3]`` and ``touches_border`` computed row by row, without the image.

    For row v (``b = (v - cy) / f``) a pixel at ``a = (u - cx) / f`` is inside when
    ``|e d_z + h d_xy|^2 <= r^2 d_z^2`` (e = camera minus pad centre, horizontal; h = pad height minus camera
    height; d = M (a, b, 1)): a quadratic ``Q2 a^2 + Q1 a + Q0 <= 0`` whose roots bound the set columns.
    Valid when the whole disc is in front of the camera (otherwise all zero, ``in_front`` False)."""
    f, W, H = cp.f, cp.width, cp.height
    h = pc[:, 2] - c[:, 2]
    e = c[:, :2] - pc[:, :2]
    al, be, ga = M[:, 2, 0], M[:, 2, 1], M[:, 2, 2]
    A = e * al[:, None] + h[:, None] * M[:, :2, 0]
    B = e * be[:, None] + h[:, None] * M[:, :2, 1]
    C = e * ga[:, None] + h[:, None] * M[:, :2, 2]
    v = np.arange(H, dtype=float)
    b = (v - cp.cy) / f
    K = B[:, None, :] * b[None, :, None] + C[:, None, :]
    L = be[:, None] * b[None, :] + ga[:, None]
    r2 = radius * radius
    Q2 = (A * A).sum(-1) - r2 * al * al
    Q1 = 2.0 * (A[:, None, :] * K).sum(-1) - 2.0 * r2 * al[:, None] * L
    Q0 = (K * K).sum(-1) - r2 * L * L
    front = _in_front(c, M, pc, radius) & (Q2 > 0)
    q2 = np.where(front, Q2, 1.0)[:, None]
    disc = Q1 * Q1 - 4.0 * q2 * Q0
    ok = front[:, None] & (disc >= 0)
    sq = np.sqrt(np.maximum(disc, 0.0))
    u_lo = np.ceil(f * (-Q1 - sq) / (2.0 * q2) + cp.cx)
    u_hi = np.floor(f * (-Q1 + sq) / (2.0 * q2) + cp.cx)
    lo = np.maximum(u_lo, 0.0)
    hi = np.minimum(u_hi, W - 1.0)
    count = np.where(ok, np.maximum(hi - lo + 1.0, 0.0), 0.0)
    m00 = count.sum(1)
    m10 = (count * 0.5 * (lo + hi)).sum(1)
    m01 = count @ v
    some = count > 0
    border = (some & ((lo == 0) | (hi == W - 1))).any(1) | some[:, 0] | some[:, H - 1]
    return DiscMoments(m00, m10, m01, border, front)


def pose_from_moments(cp: CameraParams, m00: np.ndarray, xp: np.ndarray, yp: np.ndarray,
                      diameter: float) -> np.ndarray:
    """Eqs 4.2-4.4: blob area ``m00`` (px), centroid offsets from the principal point ``xp, yp`` (px) and the
    pad diameter (m) -> ``P_i (N, 3)`` in the camera frame (m). Uses ``d_p = 2 sqrt(m00 / pi)``."""
    dp = 2.0 * np.sqrt(np.maximum(m00, 1e-12) / np.pi)
    return pose_from_centroid(cp, dp, xp, yp, diameter)


def pose_from_centroid(cp: CameraParams, dp: np.ndarray, xp: np.ndarray, yp: np.ndarray,
                       diameter: float) -> np.ndarray:
    """Eqs 4.2-4.4 from the blob diameter ``dp`` (px) and centroid offsets (px) -> (N, 3) m, camera frame."""
    dz = diameter * cp.f / np.maximum(dp, 1e-9)
    return np.stack([dz * xp / cp.f, dz * yp / cp.f, dz], axis=-1)


def correct_attitude(P_i: np.ndarray, roll: np.ndarray, pitch: np.ndarray, yaw: np.ndarray) -> np.ndarray:
    """Eq 4.9: ``P_r = R_body^inert R_cam^body P_i``: (N, 3) camera frame -> (N, 3) world axes, from the vehicle."""
    return np.einsum("nij,nj->ni", cam_to_world(roll, pitch, yaw), P_i)


class VisionMeas(NamedTuple):
    """Blob-vision estimate of the pad relative to the vehicle: r (N, 3) world axes (m), valid (N,),
    sigma (N, 3) the per-axis noise std the filter should assume (m), m00 (N,) blob area (px)."""

    r: np.ndarray
    valid: np.ndarray
    sigma: np.ndarray
    m00: np.ndarray


def vision_measure(cp: CameraParams, diameter: float, radius: float, c: np.ndarray, M: np.ndarray,
                   att_meas: np.ndarray, pc: np.ndarray, noise: np.ndarray, drop: np.ndarray,
                   att_noise: float) -> VisionMeas:
    """One camera frame. ``M (N, 3, 3)`` true camera->world rotation; ``att_meas (N, 3)`` IMU roll, pitch, yaw;
    ``noise (N, 3)`` standard normals for x_p, y_p, d_p; ``drop (N,)`` bool frame dropped."""
    mom = disc_moments(cp, c, M, pc, radius)
    valid = mom.in_front & ~mom.touches_border & (mom.m00 >= cp.min_area) & ~drop
    m00 = np.where(valid, mom.m00, 1.0)
    xp = mom.m10 / m00 - cp.cx + cp.pixel_noise * noise[:, 0]
    yp = mom.m01 / m00 - cp.cy + cp.pixel_noise * noise[:, 1]
    dp = np.maximum(2.0 * np.sqrt(m00 / np.pi) + cp.pixel_noise * noise[:, 2], 1.0)
    P_i = pose_from_centroid(cp, dp, xp, yp, diameter)
    r = correct_attitude(P_i, att_meas[:, 0], att_meas[:, 1], att_meas[:, 2])
    z = P_i[:, 2]
    s_xy = np.sqrt((z * cp.pixel_noise / cp.f) ** 2 + (z * att_noise) ** 2 + (0.02 * z) ** 2)
    s_z = z * z * cp.pixel_noise / (cp.f * diameter) + 0.03 * z  # d(d_z)/d(d_p) plus tilt-skew allowance
    sigma = np.stack([s_xy, s_xy, s_z], axis=1)
    return VisionMeas(np.where(valid[:, None], r, 0.0), valid, sigma, np.where(valid, mom.m00, 0.0))


def project(cp: CameraParams, c: np.ndarray, M: np.ndarray, X: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """World points ``X (N, K, 3)`` -> pixel coordinates (N, K, 2) (u, v) and depth (N, K)."""
    Xc = np.einsum("nji,nkj->nki", M, X - c[:, None, :])
    depth = Xc[..., 2]
    with np.errstate(divide="ignore", invalid="ignore"):
        uv = cp.f * Xc[..., :2] / depth[..., None] + np.array([cp.cx, cp.cy])
    return uv, depth


class TagMeas(NamedTuple):
    """AprilTag estimate: r (N, 3) m world axes, yaw_rel (N,) rad (vehicle yaw minus pad heading), valid (N,),
    sigma (N,) m per-axis noise std."""

    r: np.ndarray
    yaw_rel: np.ndarray
    valid: np.ndarray
    sigma: np.ndarray


def tag_measure(cp: CameraParams, tag_size: float, c: np.ndarray, M: np.ndarray, att_true: np.ndarray,
                att_meas: np.ndarray, pc: np.ndarray, heading: np.ndarray, noise: np.ndarray) -> TagMeas:
    """One frame of tag detection; ``M (N, 3, 3)`` true camera->world rotation, ``att_* (N, 3)`` true and IMU
    attitude; ``noise (N, 4)`` standard normals for x, y, z and yaw."""
    n = c.shape[0]
    if not np.any(((pc - c) ** 2).sum(1) <= cp.tag_range ** 2):  # depth <= distance: nobody can be in range
        z = np.zeros(n)
        return TagMeas(np.zeros((n, 3)), z, np.zeros(n, dtype=bool), z)
    hs = 0.5 * tag_size
    ch, sh = np.cos(heading), np.sin(heading)
    corners = np.empty((c.shape[0], 4, 3))
    for k, (i, j) in enumerate(((1, 1), (1, -1), (-1, -1), (-1, 1))):
        corners[:, k, 0] = pc[:, 0] + hs * (i * ch - j * sh)
        corners[:, k, 1] = pc[:, 1] + hs * (i * sh + j * ch)
        corners[:, k, 2] = pc[:, 2]
    uv, depth = project(cp, c, M, corners)
    inside = ((depth > 0) & (uv[..., 0] >= 0) & (uv[..., 0] <= cp.width - 1)
              & (uv[..., 1] >= 0) & (uv[..., 1] <= cp.height - 1)).all(1)
    r_cam = np.einsum("nji,nj->ni", M, pc - c)
    rng_ = r_cam[:, 2]
    valid = inside & (rng_ > 0) & (rng_ <= cp.tag_range)
    sigma = cp.tag_noise * (1.0 + cp.tag_noise_rel * np.abs(rng_))
    r_cam_meas = r_cam + sigma[:, None] * noise[:, :3]
    r = np.einsum("nij,nj->ni", cam_to_world(att_meas[:, 0], att_meas[:, 1], att_meas[:, 2]), r_cam_meas)
    yaw_rel = wrap_angle(att_true[:, 2] - heading + cp.tag_yaw_noise * noise[:, 3])
    return TagMeas(np.where(valid[:, None], r, 0.0), np.where(valid, yaw_rel, 0.0), valid, sigma)


class ImuMeas(NamedTuple):
    """IMU-derived signals: att (N, 3) roll, pitch, yaw (rad); accel (N, 3) world-frame acceleration with gravity
    removed (m/s^2); gyro (N, 3) Euler-angle rates (rad/s)."""

    att: np.ndarray
    accel: np.ndarray
    gyro: np.ndarray


def imu_measure(ip: ImuParams, att: np.ndarray, att_prev: np.ndarray, accel: np.ndarray, bias: np.ndarray,
                noise: np.ndarray, dt: float) -> ImuMeas:
    """``att, att_prev (N, 3)`` true attitude now and one step ago; ``accel (N, 3)`` true world acceleration;
    ``bias (N, 3)`` per-scenario accelerometer bias; ``noise (N, 9)`` standard normals."""
    sig_att = np.array([ip.att_noise, ip.att_noise, ip.yaw_noise])
    att_m = att + sig_att * noise[:, 0:3]
    acc_m = accel + bias + ip.accel_noise * noise[:, 3:6]
    rates = np.concatenate([att[:, :2] - att_prev[:, :2], wrap_angle(att[:, 2:] - att_prev[:, 2:])], axis=1) / dt
    return ImuMeas(att_m, acc_m, rates + ip.gyro_noise * noise[:, 6:9])
