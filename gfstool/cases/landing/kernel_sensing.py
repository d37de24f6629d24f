"""The landing kernel's sensing and estimation steps (inlined into ``kernel._run``, see its docstring):
attitude rotation and camera matrix, the blob's image moments, the AprilTag, the per-axis Kalman filter
(predict, update) and the measurement step that feeds it. Scalar code on plain arrays, numba-compiled; this
file is in ``gfstool.cases.landing``, whose sources key the numba cache of every kernel here and in
``kernel`` (``gfstool.fis.cachekey.DEPENDENCIES``)."""

from __future__ import annotations

import math

import numba as nb
import numpy as np

_step = nb.njit(cache=True, inline="always")  # the run's steps, inlined into kernel._run (see kernel._STATE)

@nb.njit(cache=True, inline="always")
def _clip(x, lo, hi):
    return min(max(x, lo), hi)


@nb.njit(cache=True)
def _rot(phi, th, psi, R):
    """Body -> world Z-Y-X rotation into R (3, 3) (``frames.rotation``)."""
    cf, sf = math.cos(phi), math.sin(phi)
    ct, st = math.cos(th), math.sin(th)
    cp, sp = math.cos(psi), math.sin(psi)
    R[0, 0] = ct * cp
    R[0, 1] = sf * st * cp - cf * sp
    R[0, 2] = cf * st * cp + sf * sp
    R[1, 0] = ct * sp
    R[1, 1] = sf * st * sp + cf * cp
    R[1, 2] = cf * st * sp - sf * cp
    R[2, 0] = -st
    R[2, 1] = sf * ct
    R[2, 2] = cf * ct


@nb.njit(cache=True)
def _cam(phi, th, psi, M):
    """Camera -> world ``R(phi, th, psi) diag(1, -1, -1)`` into M."""
    _rot(phi, th, psi, M)
    for i in range(3):
        M[i, 1] = -M[i, 1]
        M[i, 2] = -M[i, 2]


@nb.njit(cache=True, inline="always")
def _wrap(a):
    return (a + math.pi) % (2.0 * math.pi) - math.pi


@nb.njit(cache=True)
def _moments(st, c, M, pc, out):
    """``camera.disc_moments`` for one run: out = (m00, m10, m01, border, front)."""
    f, W, H, cx, cy, r = st.f, st.cam_width, st.cam_height, st.cx, st.cy, st.pad_radius
    h = pc[2] - c[2]
    e0, e1 = c[0] - pc[0], c[1] - pc[1]
    al, be, ga = M[2, 0], M[2, 1], M[2, 2]
    A0, A1 = e0 * al + h * M[0, 0], e1 * al + h * M[1, 0]
    B0, B1 = e0 * be + h * M[0, 1], e1 * be + h * M[1, 1]
    C0, C1 = e0 * ga + h * M[0, 2], e1 * ga + h * M[1, 2]
    r2 = r * r
    Q2 = A0 * A0 + A1 * A1 - r2 * al * al
    n0, n1, n2 = M[0, 2], M[1, 2], M[2, 2]
    depth = (pc[0] - c[0]) * n0 + (pc[1] - c[1]) * n1 + (pc[2] - c[2]) * n2
    front = (depth - r * math.hypot(n0, n1) > 1e-3) and Q2 > 0
    out[0] = out[1] = out[2] = out[3] = 0.0
    out[4] = 1.0 if front else 0.0
    if not front:
        return
    # rows the conic reaches: disc(b) = Q1^2 - 4 Q2 Q0 is quadratic in b = (v - cy) / f
    # Q1 = q1a b + q1b, Q0 = q0a b^2 + q0b b + q0c
    q1a = 2.0 * (A0 * B0 + A1 * B1) - 2.0 * r2 * al * be
    q1b = 2.0 * (A0 * C0 + A1 * C1) - 2.0 * r2 * al * ga
    q0a = B0 * B0 + B1 * B1 - r2 * be * be
    q0b = 2.0 * (B0 * C0 + B1 * C1) - 2.0 * r2 * be * ga
    q0c = C0 * C0 + C1 * C1 - r2 * ga * ga
    da = q1a * q1a - 4.0 * Q2 * q0a
    db = 2.0 * q1a * q1b - 4.0 * Q2 * q0b
    dc = q1b * q1b - 4.0 * Q2 * q0c
    v_lo, v_hi = 0, int(H) - 1
    if da < 0:
        dd = db * db - 4.0 * da * dc
        if dd < 0:
            return
        sq = math.sqrt(dd)
        b1 = (-db + sq) / (2.0 * da)
        b2 = (-db - sq) / (2.0 * da)
        lo_b, hi_b = min(b1, b2), max(b1, b2)
        v_lo = max(v_lo, int(math.floor(lo_b * f + cy)) - 2)
        v_hi = min(v_hi, int(math.ceil(hi_b * f + cy)) + 2)
    m00 = m10 = m01 = 0.0
    border = False
    for v in range(v_lo, v_hi + 1):
        b = (v - cy) / f
        K0 = B0 * b + C0
        K1 = B1 * b + C1
        L = be * b + ga
        Q1 = 2.0 * (A0 * K0 + A1 * K1) - 2.0 * r2 * al * L
        Q0 = K0 * K0 + K1 * K1 - r2 * L * L
        disc = Q1 * Q1 - 4.0 * Q2 * Q0
        if disc < 0:
            continue
        sq = math.sqrt(disc)
        u_lo = math.ceil(f * (-Q1 - sq) / (2.0 * Q2) + cx)
        u_hi = math.floor(f * (-Q1 + sq) / (2.0 * Q2) + cx)
        lo = max(u_lo, 0.0)
        hi = min(u_hi, W - 1.0)
        cnt = max(hi - lo + 1.0, 0.0)
        if cnt > 0:
            m00 += cnt
            m10 += cnt * 0.5 * (lo + hi)
            m01 += cnt * v
            if lo == 0 or hi == W - 1 or v == 0 or v == H - 1:
                border = True
    out[0], out[1], out[2] = m00, m10, m01
    out[3] = 1.0 if border else 0.0


@nb.njit(cache=True)
def _kf_update(fx, fP, init, z, sig, st):
    """Measurement update of the per-axis filter. fx (6,) = r, w; fP (3, 3) = rows (prr, prw, pww) per axis."""
    if not init[0]:
        for i in range(3):
            fx[i] = z[i]
            fx[3 + i] = 0.0
            fP[i, 0] = sig[i] * sig[i]
            fP[i, 1] = 0.0
            fP[i, 2] = st.v0 * st.v0
        init[0] = True
        return
    gate = st.gate
    ok = True
    if gate > 0:
        for i in range(3):
            S = fP[i, 0] + sig[i] * sig[i]
            if abs(z[i] - fx[i]) > gate * math.sqrt(S):
                ok = False
    if not ok:
        return
    for i in range(3):
        R = sig[i] * sig[i]
        prr, prw, pww = fP[i, 0], fP[i, 1], fP[i, 2]
        S = prr + R
        kr, kw = prr / S, prw / S
        y = z[i] - fx[i]
        fx[i] += kr * y
        fx[3 + i] += kw * y
        a11 = (1.0 - kr) * prr
        a12 = (1.0 - kr) * prw
        a21 = -kw * prr + prw
        a22 = -kw * prw + pww
        fP[i, 0] = a11 * (1.0 - kr) + kr * kr * R
        fP[i, 1] = -a11 * kw + a12 + kr * kw * R
        fP[i, 2] = -a21 * kw + a22 + kw * kw * R


@_step
def _kf_predict(fx, fP, acc_m, dt, qpsd):
    """Time update of the per-axis filter (``kalman.predict``) over dt s with the measured acceleration acc_m."""
    for i in range(3):
        fx[i] = fx[i] + dt * fx[3 + i] + (-0.5 * dt * dt) * acc_m[i]
        fx[3 + i] = fx[3 + i] + (-dt) * acc_m[i]
        prr, prw, pww = fP[i, 0], fP[i, 1], fP[i, 2]
        fP[i, 0] = prr + 2.0 * dt * prw + dt * dt * pww + qpsd * dt ** 3 / 3
        fP[i, 1] = prw + dt * pww + qpsd * dt ** 2 / 2
        fP[i, 2] = pww + qpsd * dt


@_step
def _vision(st, p, M, Mm, pc, cam_noise, s, j, dropped, mom, Pi, vis_r):
    """Blob vision (eqs 4.1-4.9, ``camera.vision_measure``) at camera frame j: the pad relative to the vehicle
    into vis_r (3,) m, world frame, rotated by the measured attitude Mm; -> (valid, sigma_xy m, sigma_z m)."""
    f, cx, cy, radius = st.f, st.cx, st.cy, st.pad_radius
    _moments(st, p, M, pc, mom)
    vis_valid = mom[4] > 0 and mom[3] == 0 and mom[0] >= st.min_area and not dropped
    pn = st.pixel_noise
    m00 = mom[0] if vis_valid else 1.0
    xp = mom[1] / m00 - cx + pn * cam_noise[s, j, 0]
    yp = mom[2] / m00 - cy + pn * cam_noise[s, j, 1]
    dp = max(2.0 * math.sqrt(m00 / math.pi) + pn * cam_noise[s, j, 2], 1.0)
    diam = 2.0 * radius
    dz = diam * f / max(dp, 1e-9)
    Pi[0], Pi[1], Pi[2] = dz * xp / f, dz * yp / f, dz
    for i in range(3):
        vis_r[i] = Mm[i, 0] * Pi[0] + Mm[i, 1] * Pi[1] + Mm[i, 2] * Pi[2] if vis_valid else 0.0
    zc = Pi[2]
    s_xy = math.sqrt((zc * pn / f) ** 2 + (zc * st.att_noise) ** 2 + (0.02 * zc) ** 2)
    s_z = zc * zc * pn / (f * diam) + 0.03 * zc
    return vis_valid, s_xy, s_z


@_step
def _tag(st, p, pc, hd, M, Mm, yaw, tag_noise, s, j, tmp, tag_r):
    """The AprilTag (``camera.tag_measure``) at camera frame j: all four corners in the image and within range ->
    the pad relative to the vehicle into tag_r (3,) m, world frame; -> (valid, sigma m, relative yaw rad)."""
    W, H, f, cx, cy = st.cam_width, st.cam_height, st.f, st.cx, st.cy
    hs = 0.5 * st.tag_size
    tag_valid = False
    tag_sig = 0.0
    yaw_rel = 0.0
    dx, dy, dzz = pc[0] - p[0], pc[1] - p[1], pc[2] - p[2]
    if math.sqrt(dx * dx + dy * dy + dzz * dzz) <= st.tag_range:
        ch, sh = math.cos(hd), math.sin(hd)
        inside = True
        for (ci, cj) in ((1.0, 1.0), (1.0, -1.0), (-1.0, -1.0), (-1.0, 1.0)):
            X0 = pc[0] + hs * (ci * ch - cj * sh) - p[0]
            X1 = pc[1] + hs * (ci * sh + cj * ch) - p[1]
            X2 = pc[2] - p[2]
            xc0 = M[0, 0] * X0 + M[1, 0] * X1 + M[2, 0] * X2
            xc1 = M[0, 1] * X0 + M[1, 1] * X1 + M[2, 1] * X2
            dep = M[0, 2] * X0 + M[1, 2] * X1 + M[2, 2] * X2
            if not dep > 0:
                inside = False
                break
            uu = f * xc0 / dep + cx
            vv = f * xc1 / dep + cy
            if not (uu >= 0 and uu <= W - 1 and vv >= 0 and vv <= H - 1):
                inside = False
                break
        for i in range(3):
            tmp[i] = M[0, i] * dx + M[1, i] * dy + M[2, i] * dzz
        rng_ = tmp[2]
        tag_valid = inside and rng_ > 0 and rng_ <= st.tag_range
        if tag_valid:
            tag_sig = st.tag_noise * (1.0 + st.tag_noise_rel * abs(rng_))
            for i in range(3):
                tmp[i] += tag_sig * tag_noise[s, j, i]
            for i in range(3):
                tag_r[i] = Mm[i, 0] * tmp[0] + Mm[i, 1] * tmp[1] + Mm[i, 2] * tmp[2]
            yaw_rel = _wrap(yaw - hd + st.tag_yaw_noise * tag_noise[s, j, 3])
    return tag_valid, tag_sig, yaw_rel


@_step
def _measured(st, t, vis_ok, tag_ok, s_xy, s_z, tag_sig, fx, fP, init, vis_r, tag_r, sig, zz, raw_e, raw_de, ie,
              raw_t, last_meas, integrate):
    """A camera frame's accepted measurements at t s: the filter's updates (tag, then blob) and the thesis PID's
    raw error memory (error raw_e = -z for the tag's z, else the blob's, its rate raw_de over the gap since the last
    one at raw_t s, with ``integrate`` the x, y integral ie by the trapezoid rule) -> (raw_t, last_meas) s."""
    if tag_ok:
        sig[0] = sig[1] = sig[2] = tag_sig
        _kf_update(fx, fP, init, tag_r, sig, st)
    if vis_ok:
        sig[0], sig[1], sig[2] = s_xy, s_xy, s_z
        _kf_update(fx, fP, init, vis_r, sig, st)
    if not (vis_ok or tag_ok):
        return raw_t, last_meas
    for i in range(3):
        zz[i] = tag_r[i] if tag_ok else vis_r[i]
    fresh = raw_t > -np.inf
    gap = t - raw_t if fresh else 1.0
    for i in range(3):
        en = -zz[i]
        if fresh:
            raw_de[i] = (en - raw_e[i]) / gap
        if integrate and fresh and i < 2:
            ie[i] += 0.5 * (en + raw_e[i]) * gap
        raw_e[i] = en
    return t, t
