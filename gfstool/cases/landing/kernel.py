"""Fused numba kernel of the landing simulation: the same model as ``sim.simulate``'s numpy path, one run per thread.

The numpy path advances all N = P * S runs in lockstep, one array operation per model equation; at small N its
cost is the per-call overhead (about 60 numpy calls per 1/60 s step). Here every run is an independent scalar
loop (vehicle, pad, IMU, camera moments, AprilTag, filter, mission, PID/FLC) compiled by numba and spread over
the cores with ``prange``; runs never interact, so the result does not depend on the batch or the thread count.

What travels into the kernel (named tuples of ``kernel_types``, re-exported here; numba passes them as records,
fields by name): ``KernelSettings``
(every model constant and the run's rates and flags, built by ``kernel_settings``), ``KernelDraws`` and
``sim.SensorDraws`` (the scenarios' random draws), ``KernelControl`` (PID gains, FLC parameter rows, output
limits), the FLC's ``FastFis`` structure, and ``KernelOutputs`` (the preallocated results).

Equivalences with the numpy path (checked by tests/test_landing_fast.py):
- the filter's 6x6 covariance is block-diagonal per axis (diagonal initial covariance, per-axis process noise,
  ``H = [I 0]``, diagonal measurement noise), so it is kept as three 2x2 blocks; the innovation gate still
  accepts or rejects the whole 3-vector;
- the FLC is table 4.1's FIS (``controllers.axis_fis_spec``) evaluated by the one FIS kernel,
  ``gfstool.fis.fast.fis_eval_table`` (inputs clipped to [-1, 1], min AND, min implication, max aggregation,
  centroid on the 201-point grid, 0 when no rule fires), its output MFs tabulated on the grid once per run;
- the blob moments are ``camera.disc_moments`` row by row, restricted to the rows the conic can reach (plus a
  two-row margin; every row outside has no real root).
Floating-point summation order differs (e.g. 2x2 blocks instead of 6x6 products), so trajectories agree to
rounding, and metrics agree exactly unless a rounding difference flips a threshold decision.
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from gfstool.cases.landing.kernel_types import (  # noqa: F401 (the kernel's types, re-exported)
    KernelControl, KernelDraws, KernelOutputs, KernelSettings, kernel_settings)
from gfstool.fis.fast import RES, WORK, fis_eval_table, output_table, private_copy

GRAVITY = 9.81
ARM, TRACK, APPROACH, LAND, ABORT, LANDED, FAILED = range(7)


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


@nb.njit(cache=True)
def _wp(st, p, tx, ty, tz, out):
    g = st.wp_gain
    v0, v1, v2 = g * (tx - p[0]), g * (ty - p[1]), g * (tz - p[2])
    s = min(1.0, st.wp_speed / max(math.hypot(v0, v1), 1e-12))
    out[0], out[1], out[2] = v0 * s, v1 * s, _clip(v2, -1.0, 1.0)


@nb.njit(cache=True, inline="always")
def _touchdown(r0, r1, radius):
    """A touchdown (r0, r1) m from the pad centre: (offset m, success, landed, done, mode LANDED)."""
    offset = math.hypot(r0, r1)
    return offset, offset <= radius, True, True, LANDED


@nb.njit(cache=True, inline="always")  # into _run: no call level per control step (issue 11)
def _flc(fs, ip, cons, tab, sc, e, de, u, x, y, work):
    """The four table-4.1 FLCs (x, y, z, yaw) of one individual through ``gfstool.fis.fast.fis_eval_table``:
    ``fs`` the axis FIS's structure, ``ip (4, 10, 4)`` its input parameter rows per axis, ``cons (25, 1)``,
    ``tab (4, 5, N)`` the output MFs on the grid per axis (``output_table``), ``sc (4, 3)`` scales (k_e, k_de,
    k_u); ``e, de (4,) -> u (4,)``; x (2,), y (1,), work: scratch."""
    for a in range(4):
        x[0] = e[a] * sc[a, 0]
        x[1] = de[a] * sc[a, 1]
        fis_eval_table(fs, ip[a], cons, tab[a], x, y, work)
        u[a] = y[0] * sc[a, 2]


@nb.njit(cache=True)
def _run(n, S, st, dr, sn, ctl, fis, out):
    """Run n = q S + s: individual q (its FLC parameters, or the PID) on scenario s."""
    s = n % S
    q = n // S
    T, ce, ke, est_filter, is_fuzzy, record = st.T, st.camera_every, st.control_every, st.est_filter, st.fuzzy, \
        st.record
    p0, psi0, gps, speed, head0, yaw_rates = dr.p0, dr.psi0, dr.gps, dr.speed, dr.head0, dr.yaw_rates
    wind, imu_noise, imu_bias, cam_noise, cam_drop, tag_noise = sn
    gains = ctl.gains
    out_f, out_i, mode_log, rec, rec_b = out.out_f, out.out_i, out.mode_log, out.rec, out.rec_b
    # the FLC: this thread's own copies (shared arrays would share reference counts, see fis.fast.private_copy)
    fs = private_copy(fis)
    f_ip = ctl.ip[q].copy()
    f_cons = ctl.cons.copy()
    f_sc = ctl.scales[q].copy()
    f_x = np.zeros(2)
    f_y = np.zeros(1)
    f_work = np.empty(fs.ints[WORK])
    f_tab = np.empty((4, fs.out_type.shape[0], fs.ints[RES]))
    if is_fuzzy:
        f_op = ctl.op[q].copy()
        for a in range(4):
            output_table(fs, f_op[a], f_tab[a])
    dt = st.dt
    dtc = dt * ke
    W, H, f, cx, cy = st.cam_width, st.cam_height, st.f, st.cx, st.cy
    radius = st.pad_radius
    # vehicle
    p = p0[s].copy()
    v = np.zeros(3)
    acc_a = np.zeros(3)
    vi = np.zeros(3)
    psi, roll, pitch = psi0[s], 0.0, 0.0
    # pad
    pc = np.array([0.0, 0.0, st.pad_height])
    hd = head0[s]
    spd = speed[s]
    pv = np.array([spd * math.cos(hd), spd * math.sin(hd), 0.0])
    n_seg = yaw_rates.shape[1]
    # filter
    fx = np.zeros(6)
    fP = np.zeros((3, 3))
    init = np.zeros(1, dtype=np.bool_)
    qpsd = st.accel_psd
    # mission
    mode, t_enter, cov_since, retries = ARM, 0.0, -1.0, 0
    acc_true = np.zeros(3)
    att_prev = np.array([0.0, 0.0, psi])
    att = np.zeros(3)
    att_m = np.zeros(3)
    acc_m = np.zeros(3)
    last_meas = -np.inf
    raw_e = np.zeros(4)
    raw_de = np.zeros(4)
    raw_t = -np.inf
    ie = np.zeros(4)
    yaw_e, yaw_de, yaw_t = 0.0, 0.0, -np.inf
    v_sp = np.zeros(3)
    r_sp = 0.0
    done = success = landed = False
    offset = t_land = np.nan
    effort = 0.0
    losses = 0
    was_lost = False
    vis_ok = tag_ok = False
    vis_r = np.zeros(3)
    tag_r = np.zeros(3)
    M = np.zeros((3, 3))
    Mm = np.zeros((3, 3))
    mom = np.zeros(5)
    Pi = np.zeros(3)
    sig = np.zeros(3)
    zz = np.zeros(3)
    e = np.zeros(4)
    de = np.zeros(4)
    u = np.zeros(4)
    wpv = np.zeros(3)
    tmp = np.zeros(3)
    corners = ((1.0, 1.0), (1.0, -1.0), (-1.0, -1.0), (-1.0, 1.0))
    hs = 0.5 * st.tag_size
    kc = 0
    a_h_max = min(st.a_max_xy, GRAVITY * math.tan(st.tilt_max))
    k_lag = 1.0 - math.exp(-dt / st.tau_att)
    n_ctrl = mode_log.shape[0]
    for k in range(T):
        t = k * dt
        att[0], att[1], att[2] = roll, pitch, psi
        att_m[0] = att[0] + st.att_noise * imu_noise[s, k, 0]
        att_m[1] = att[1] + st.att_noise * imu_noise[s, k, 1]
        att_m[2] = att[2] + st.yaw_noise * imu_noise[s, k, 2]
        for i in range(3):
            acc_m[i] = acc_true[i] + imu_bias[s, i] + st.accel_noise * imu_noise[s, k, 3 + i]
        if k > 0 and init[0]:
            for i in range(3):
                fx[i] = fx[i] + dt * fx[3 + i] + (-0.5 * dt * dt) * acc_m[i]
                fx[3 + i] = fx[3 + i] + (-dt) * acc_m[i]
                prr, prw, pww = fP[i, 0], fP[i, 1], fP[i, 2]
                fP[i, 0] = prr + 2.0 * dt * prw + dt * dt * pww + qpsd * dt ** 3 / 3
                fP[i, 1] = prw + dt * pww + qpsd * dt ** 2 / 2
                fP[i, 2] = pww + qpsd * dt
        if k % ce == 0:
            j = k // ce
            _cam(roll, pitch, psi, M)
            _cam(att_m[0], att_m[1], att_m[2], Mm)
            # ---- blob vision (eqs 4.1-4.9)
            _moments(st, p, M, pc, mom)
            vis_valid = mom[4] > 0 and mom[3] == 0 and mom[0] >= st.min_area and not cam_drop[s, j]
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
            # ---- AprilTag
            tag_valid = False
            tag_sig = 0.0
            yaw_rel = 0.0
            dx, dy, dzz = pc[0] - p[0], pc[1] - p[1], pc[2] - p[2]
            if math.sqrt(dx * dx + dy * dy + dzz * dzz) <= st.tag_range:
                ch, sh = math.cos(hd), math.sin(hd)
                inside = True
                for (ci, cj) in corners:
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
                    yaw_rel = _wrap(att[2] - hd + st.tag_yaw_noise * tag_noise[s, j, 3])
            vis_ok = vis_valid and not done
            tag_ok = tag_valid and not done
            if tag_ok:
                sig[0] = sig[1] = sig[2] = tag_sig
                _kf_update(fx, fP, init, tag_r, sig, st)
            if vis_ok:
                sig[0], sig[1], sig[2] = s_xy, s_xy, s_z
                _kf_update(fx, fP, init, vis_r, sig, st)
            if vis_ok or tag_ok:
                for i in range(3):
                    zz[i] = tag_r[i] if tag_ok else vis_r[i]
                fresh = raw_t > -np.inf
                gap = t - raw_t if fresh else 1.0
                flying = mode == APPROACH or mode == LAND
                for i in range(3):
                    en = -zz[i]
                    if fresh:
                        raw_de[i] = (en - raw_e[i]) / gap
                    if (not est_filter) and flying and fresh and i < 2:
                        ie[i] += 0.5 * (en + raw_e[i]) * gap
                    raw_e[i] = en
                raw_t = t
                last_meas = t
            if tag_ok:
                if yaw_t > -np.inf:
                    yaw_de = (yaw_rel - yaw_e) / (t - yaw_t)
                yaw_e = yaw_rel
                yaw_t = t

        if k % ke == 0:
            cov = math.sqrt(fP[0, 0] ** 2 + fP[1, 0] ** 2 + fP[2, 0] ** 2) if init[0] else np.inf
            tracked = init[0] and (t - last_meas <= st.lost_timeout)
            height = -fx[2]
            off_xy = math.hypot(fx[0], fx[1])
            spd_rel = math.sqrt(fx[3] ** 2 + fx[4] ** 2 + fx[5] ** 2)
            # ---- mission state machine (mission.step)
            prev = mode
            since = t - t_enter
            new = mode
            if mode == ARM and since >= st.arm_time:
                new = TRACK
            cov_ok = tracked and cov < st.cov_enter
            cs = (t if cov_since < 0 else cov_since) if cov_ok else -1.0
            if mode == TRACK and cov_ok and t - cs >= st.cov_hold:
                new = APPROACH
            if mode == TRACK and since > st.seek_timeout:
                new = FAILED
            lost = (not tracked) or cov > st.cov_abort
            fly = mode == APPROACH or mode == LAND
            abort = fly and lost and height > st.commit_alt
            near = off_xy < st.prox_xy and spd_rel < st.prox_v
            if mode == APPROACH and (not abort) and near:
                new = LAND
            if abort:
                new = ABORT
            old_retries = retries
            if abort:
                retries += 1
            if mode == ABORT and p[2] >= st.search_alt - 0.2:
                new = FAILED if old_retries > st.max_retries else TRACK
            if new != LANDED and new != FAILED and t > st.t_max:
                new = FAILED
            if new != mode:
                t_enter = t
                cov_since = -1.0
            else:
                cov_since = cs
            mode = new
            flying = mode == APPROACH or mode == LAND
            if mode == APPROACH and prev != APPROACH:
                for i in range(4):
                    ie[i] = 0.0
            v_sp[0] = v_sp[1] = v_sp[2] = 0.0
            r_sp = 0.0
            if mode == TRACK:
                if tracked:
                    gx, gy = p[0] + fx[0], p[1] + fx[1]
                else:
                    gx, gy = pc[0] + gps[s, 0], pc[1] + gps[s, 1]
                _wp(st, p, gx, gy, st.search_alt, v_sp)
            if mode == ABORT:
                _wp(st, p, p[0], p[1], st.search_alt, v_sp)
            if flying:
                z_ref = st.approach_alt if mode == APPROACH else st.land_target
                if est_filter:
                    e[0], e[1], e[2], e[3] = -fx[0], -fx[1], height - z_ref, yaw_e
                    de[0], de[1], de[2], de[3] = -fx[3], -fx[4], -fx[5], yaw_de
                    ie[0] += e[0] * dtc
                    ie[1] += e[1] * dtc
                else:
                    e[0], e[1], e[2], e[3] = raw_e[0], raw_e[1], raw_e[2] - z_ref, yaw_e
                    de[0], de[1], de[2], de[3] = raw_de[0], raw_de[1], raw_de[2], yaw_de
                if is_fuzzy:
                    _flc(fs, f_ip, f_cons, f_tab, f_sc, e, de, u, f_x, f_y, f_work)
                else:
                    for i in range(4):
                        iec = _clip(ie[i], -st.pid_i_max, st.pid_i_max)
                        u[i] = -(gains[s, i, 0] * e[i] + gains[s, i, 1] * iec + gains[s, i, 2] * de[i])
                for i in range(4):
                    u[i] = _clip(u[i], -ctl.u_max[i], ctl.u_max[i])
                v_sp[0], v_sp[1], v_sp[2] = u[0], u[1], u[2]
                r_sp = u[3]
                effort += (u[0] * u[0] + u[1] * u[1] + u[2] * u[2]) * dtc
                h_est = height if est_filter else raw_e[2]
                if mode == LAND and h_est <= st.cutoff and not done:
                    h_gear = max(p[2] - st.gear - pc[2], 0.0)
                    vz = v[2] - pv[2]
                    drop = (vz + math.sqrt(vz * vz + 2 * GRAVITY * h_gear)) / GRAVITY
                    r0 = p[0] - pc[0] + (v[0] - pv[0]) * drop
                    r1 = p[1] - pc[1] + (v[1] - pv[1]) * drop
                    offset, success, landed, done, mode = _touchdown(r0, r1, radius)
                    t_land, t_enter = t + drop, t
            lost_now = flying and (t - last_meas > st.loss_gap)
            if lost_now and not was_lost:
                losses += 1
            was_lost = lost_now
            if mode == FAILED:
                done = True
            mode_log[kc, n] = mode
            if record:
                for i in range(3):
                    rec[0, kc, n, i] = p[i]
                    rec[1, kc, n, i] = pc[i]
                    rec[2, kc, n, i] = fx[i] if init[0] else np.nan
                    rec[3, kc, n, i] = pc[i] - p[i]
                    rec[4, kc, n, i] = v_sp[i]
                    rec[5, kc, n, i] = att[i]
                    rec[6, kc, n, i] = vis_r[i] if vis_ok else np.nan
                    rec[7, kc, n, i] = tag_r[i] if tag_ok else np.nan
                    rec[8, kc, n, i] = cov if (init[0] and i == 0) else np.nan
                rec_b[0, kc, n] = vis_ok
                rec_b[1, kc, n] = tag_ok
            kc += 1
            if done:
                break

        # ---- physics: vehicle (vehicle.step) and pad (platform.step_pad)
        att_prev[0], att_prev[1], att_prev[2] = att[0], att[1], att[2]
        if not done:
            sx, sy = v_sp[0], v_sp[1]
            hh = math.hypot(sx, sy)
            scl = min(1.0, st.v_max_xy / max(hh, 1e-12))
            tmp[0], tmp[1] = sx * scl, sy * scl
            tmp[2] = _clip(v_sp[2], -st.v_max_down, st.v_max_up)
            rr = _clip(r_sp, -st.yaw_rate_max, st.yaw_rate_max)
            a_cmd0 = a_cmd1 = a_cmd2 = 0.0
            for i in range(3):
                ki = st.ki_z if i == 2 else st.ki_xy
                tau = st.tau_z if i == 2 else st.tau_xy
                err = tmp[i] - v[i]
                vi[i] = _clip(vi[i] + ki * err * dt, -st.i_max, st.i_max)
                ac = err / tau + vi[i]
                if i == 0:
                    a_cmd0 = ac
                elif i == 1:
                    a_cmd1 = ac
                else:
                    a_cmd2 = ac
            hh = math.hypot(a_cmd0, a_cmd1)
            scl = min(1.0, a_h_max / max(hh, 1e-12))
            a_cmd0 *= scl
            a_cmd1 *= scl
            a_cmd2 = _clip(a_cmd2, -st.a_max_down, st.a_max_up)
            acc_a[0] += (a_cmd0 - acc_a[0]) * k_lag
            acc_a[1] += (a_cmd1 - acc_a[1]) * k_lag
            acc_a[2] += (a_cmd2 - acc_a[2]) * k_lag
            for i in range(3):
                tmp[i] = v[i]
                v[i] = v[i] + (acc_a[i] + st.k_drag * (wind[s, k, i] - v[i])) * dt
                p[i] = p[i] + v[i] * dt
            if p[2] < 0.0:
                p[2] = 0.0
                v[2] = max(v[2], 0.0)
            for i in range(3):
                acc_true[i] = (v[i] - tmp[i]) / dt
            psi = psi + rr * dt
            c_, s_ = math.cos(psi), math.sin(psi)
            af = c_ * acc_a[0] + s_ * acc_a[1]
            al = -s_ * acc_a[0] + c_ * acc_a[1]
            az = GRAVITY + acc_a[2]
            nrm = math.sqrt(af * af + al * al + az * az)
            roll = math.asin(_clip(-al / nrm, -1.0, 1.0))
            pitch = math.atan2(af, az)
        else:
            acc_true[0] = acc_true[1] = acc_true[2] = 0.0
        seg = min(int(t / st.seg_dt), n_seg - 1)
        yr = yaw_rates[s, seg]
        h_mid = hd + 0.5 * yr * dt
        hd = hd + yr * dt
        pc[0] += spd * math.cos(h_mid) * dt
        pc[1] += spd * math.sin(h_mid) * dt
        pv[0], pv[1] = spd * math.cos(hd), spd * math.sin(hd)
        if mode == LAND and not done and p[2] - st.gear - pc[2] <= 0.0:
            offset, success, landed, done, mode = _touchdown(p[0] - pc[0], p[1] - pc[1], radius)
            t_land, t_enter = t + dt, t + dt
    if not done:
        mode = FAILED
        mode_log[kc - 1, n] = FAILED
    for r in range(kc, n_ctrl):
        mode_log[r, n] = mode
    out_f[n, 0] = offset
    out_f[n, 1] = t_land
    out_f[n, 2] = effort
    out_i[n, 0] = 1 if success else 0
    out_i[n, 1] = 1 if landed else 0
    out_i[n, 2] = losses
    out_i[n, 3] = retries
    out_i[n, 4] = mode
    out_i[n, 5] = kc


@nb.njit(cache=True, parallel=True)
def run_batch(N, S, st, dr, sn, ctl, fis, out):
    """All N = P S runs, one per prange iteration: ``st`` ``KernelSettings``, ``dr`` ``KernelDraws``, ``sn``
    ``sim.SensorDraws``, ``ctl``
    ``KernelControl``, ``fis`` the FLC axis FIS's ``FastFis``, ``out`` ``KernelOutputs`` (filled)."""
    for n in nb.prange(N):
        _run(n, S, st, dr, sn, ctl, fis, out)
