"""Fused numba kernel of the landing simulation: the same model as ``sim.simulate``'s numpy path, one run per thread.

The numpy path advances all N = P * S runs in lockstep, one array operation per model equation; at small N its
cost is the per-call overhead (about 60 numpy calls per 1/60 s step). Here every run is an independent scalar
loop (vehicle, pad, IMU, camera moments, AprilTag, filter, mission, PID/FLC) compiled by numba and spread over
the cores with ``prange``; runs never interact, so the result does not depend on the batch or the thread count.

``_run`` is the loop over the physics steps; it calls the steps (``_kf_predict``, ``_vision``, ``_tag``,
``_measured``: the sensing and estimation steps of ``kernel_sensing``; ``_mission_step``, ``_guidance``, ``_errors``, ``_pid`` / ``_flc``, ``_command``,
``_vehicle_step``, ``_pad_step``, ...; numba ``inline="always"``), which take plain arrays and scalars (and the
all-scalar ``KernelSettings``). The arrays of the named tuples are taken out once at the top of ``_run``; the
run's own state arrays are fields of one record (``_STATE``), see the comment there for why.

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
from gfstool.cases.landing.kernel_sensing import (  # noqa: F401 (_moments, _kf_update: tests call them here)
    _cam, _clip, _kf_predict, _kf_update, _measured, _moments, _step, _tag, _vision)
from gfstool.fis.fast import RES, WORK, fis_eval_table, output_table, private_copy

GRAVITY = 9.81
ARM, TRACK, APPROACH, LAND, ABORT, LANDED, FAILED = range(7)
# One run's state and scratch arrays, as the fields of one record (``_new_state``): a record's array fields carry
# no reference count, so passing them to the inlined steps costs nothing; with ``np.zeros`` arrays each array
# argument of each step call was an atomic incref / decref pair (1.10-1.17x CPU, docs/benchmarks.md).
_V3 = ("p", "v", "acc_a", "vi", "pc", "pv", "acc_true", "att", "att_m", "acc_m", "v_sp", "vis_r", "tag_r", "Pi",
       "sig", "zz", "tmp")
_STATE = np.dtype([(k, np.float64, (3,)) for k in _V3] + [
    ("fx", np.float64, (6,)), ("fP", np.float64, (3, 3)), ("M", np.float64, (3, 3)), ("Mm", np.float64, (3, 3)),
    ("mom", np.float64, (5,)), ("raw_e", np.float64, (4,)), ("raw_de", np.float64, (4,)), ("ie", np.float64, (4,)),
    ("e", np.float64, (4,)), ("de", np.float64, (4,)), ("u", np.float64, (4,)), ("u_max", np.float64, (4,)),
    ("gains", np.float64, (4, 3))], align=True)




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


# ---- the run's steps (_run calls them; they take arrays and scalars, the named tuples' arrays unpacked once in
# _run: no array is taken out of a tuple inside the loop; ``st`` is KernelSettings, scalars only)


@_step
def _flc_setup(fis, ip, op, cons, scales, q, is_fuzzy):
    """Individual q's FLC as ``_flc`` takes it, this thread's own copies (shared arrays would share reference
    counts, see ``fis.fast.private_copy``): (FIS structure, input rows, consequents, scales, output tables
    (4, 5, N) when ``is_fuzzy``, input x (2,), output y (1,), work)."""
    fs = private_copy(fis)
    f_tab = np.empty((4, fs.out_type.shape[0], fs.ints[RES]))
    if is_fuzzy:
        f_op = op[q].copy()
        for a in range(4):
            output_table(fs, f_op[a], f_tab[a])
    return fs, ip[q].copy(), cons.copy(), scales[q].copy(), f_tab, np.zeros(2), np.zeros(1), np.empty(fs.ints[WORK])



@_step
def _mission_step(st, mode, t_enter, cov_since, retries, t, tracked, cov, height, off_xy, spd_rel, alt):
    """One control step of the mission state machine (``mission.step``) at t s: the filter's tracked flag,
    covariance norm cov m, height above the pad, horizontal offset m, relative speed m/s and the vehicle's
    altitude alt m -> (mode, t_enter s, cov_since s, retries)."""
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
    if mode == ABORT and alt >= st.search_alt - 0.2:
        new = FAILED if old_retries > st.max_retries else TRACK
    if new != LANDED and new != FAILED and t > st.t_max:
        new = FAILED
    if new != mode:
        return new, t, -1.0, retries
    return new, t_enter, cs, retries


@_step
def _guidance(st, mode, tracked, p, fx, pc, gps, s, v_sp):
    """The waypoint modes' velocity set-point v_sp (3,) m/s: TRACK flies at search altitude to the filter's pad
    estimate (the rover's reported GPS position until it tracks), ABORT climbs in place; other modes 0."""
    v_sp[0] = v_sp[1] = v_sp[2] = 0.0
    if mode == TRACK:
        if tracked:
            gx, gy = p[0] + fx[0], p[1] + fx[1]
        else:
            gx, gy = pc[0] + gps[s, 0], pc[1] + gps[s, 1]
        _wp(st, p, gx, gy, st.search_alt, v_sp)
    if mode == ABORT:
        _wp(st, p, p[0], p[1], st.search_alt, v_sp)


@_step
def _errors(st, mode, est_filter, fx, height, raw_e, raw_de, yaw_e, yaw_de, ie, dtc, e, de):
    """The controllers' errors e (4,) and rates de (4,) in APPROACH / LAND (x, y, height above the target
    altitude, yaw) from the filter's estimate (its x, y integral ie advanced by dtc s) or the raw measurement."""
    z_ref = st.approach_alt if mode == APPROACH else st.land_target
    if est_filter:
        e[0], e[1], e[2], e[3] = -fx[0], -fx[1], height - z_ref, yaw_e
        de[0], de[1], de[2], de[3] = -fx[3], -fx[4], -fx[5], yaw_de
        ie[0] += e[0] * dtc
        ie[1] += e[1] * dtc
    else:
        e[0], e[1], e[2], e[3] = raw_e[0], raw_e[1], raw_e[2] - z_ref, yaw_e
        de[0], de[1], de[2], de[3] = raw_de[0], raw_de[1], raw_de[2], yaw_de


@_step
def _pid(g, i_max, e, ie, de, u):
    """The thesis PID per axis (``controllers.pid``): u = -(kp e + ki clip(ie, +-i_max) + kd de)."""
    for i in range(4):
        iec = _clip(ie[i], -i_max, i_max)
        u[i] = -(g[i, 0] * e[i] + g[i, 1] * iec + g[i, 2] * de[i])


@_step
def _command(u, u_max, v_sp, effort, dtc):
    """The controller outputs u (4,) clipped to +-u_max into the velocity set-point v_sp (3,) m/s -> (yaw rate
    set-point rad/s, effort plus the step's squared set-point times dtc s)."""
    for i in range(4):
        u[i] = _clip(u[i], -u_max[i], u_max[i])
    v_sp[0], v_sp[1], v_sp[2] = u[0], u[1], u[2]
    return u[3], effort + (u[0] * u[0] + u[1] * u[1] + u[2] * u[2]) * dtc


@_step
def _cutoff_drop(st, p, v, pc, pv):
    """Motor cut-off in LAND: the free fall from the gear's height above the deck at the vehicle's velocity
    relative to the pad -> (touchdown offset x, y m from the pad centre, fall time s)."""
    h_gear = max(p[2] - st.gear - pc[2], 0.0)
    vz = v[2] - pv[2]
    drop = (vz + math.sqrt(vz * vz + 2 * GRAVITY * h_gear)) / GRAVITY
    r0 = p[0] - pc[0] + (v[0] - pv[0]) * drop
    r1 = p[1] - pc[1] + (v[1] - pv[1]) * drop
    return r0, r1, drop


@_step
def _record(rec, rec_b, kc, n, p, pc, fx, init, v_sp, att, vis_r, vis_ok, tag_r, tag_ok, cov):
    """Control step kc of run n into the trajectory rows (``KernelOutputs.rec`` / ``rec_b``)."""
    for i in range(3):
        rec[0, kc, n, i] = p[i]
        rec[1, kc, n, i] = pc[i]
        rec[2, kc, n, i] = fx[i] if init else np.nan
        rec[3, kc, n, i] = pc[i] - p[i]
        rec[4, kc, n, i] = v_sp[i]
        rec[5, kc, n, i] = att[i]
        rec[6, kc, n, i] = vis_r[i] if vis_ok else np.nan
        rec[7, kc, n, i] = tag_r[i] if tag_ok else np.nan
        rec[8, kc, n, i] = cov if (init and i == 0) else np.nan
    rec_b[0, kc, n] = vis_ok
    rec_b[1, kc, n] = tag_ok


@_step
def _vehicle_step(st, v_sp, r_sp, w0, w1, w2, a_h_max, k_lag, p, v, vi, acc_a, acc_true, tmp, psi):
    """One physics step of the vehicle (``vehicle.step``): velocity set-point v_sp (3,) m/s and yaw rate r_sp
    rad/s through the velocity loop, the attitude lag and drag in the wind; p, v, vi, acc_a, acc_true (3,)
    updated in place -> (psi, roll, pitch) rad."""
    dt = st.dt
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
    wk = (w0, w1, w2)
    for i in range(3):
        tmp[i] = v[i]
        v[i] = v[i] + (acc_a[i] + st.k_drag * (wk[i] - v[i])) * dt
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
    return psi, roll, pitch


@_step
def _pad_step(dt, yr, hd, spd, pc, pv):
    """One physics step of the pad (``platform.step_pad``): heading hd rad turning at its segment's yaw rate,
    position pc and velocity pv (3,) at speed spd m/s, in place -> the new heading."""
    h_mid = hd + 0.5 * yr * dt
    hd = hd + yr * dt
    pc[0] += spd * math.cos(h_mid) * dt
    pc[1] += spd * math.sin(h_mid) * dt
    pv[0], pv[1] = spd * math.cos(hd), spd * math.sin(hd)
    return hd


@_step
def _store(out_f, out_i, mode_log, n, kc, mode, offset, t_land, effort, success, landed, losses, retries):
    """Run n's outcome into ``KernelOutputs`` (its mode after the last of its kc control steps fills mode_log)."""
    for r in range(kc, mode_log.shape[0]):
        mode_log[r, n] = mode
    out_f[n, 0], out_f[n, 1], out_f[n, 2] = offset, t_land, effort
    out_i[n, 0] = 1 if success else 0
    out_i[n, 1] = 1 if landed else 0
    out_i[n, 2], out_i[n, 3], out_i[n, 4], out_i[n, 5] = losses, retries, mode, kc


@nb.njit(cache=True)
def _run(n, S, st, dr, sn, ctl, fis, out, state):
    """Run n = q S + s: individual q (its FLC parameters, or the PID) on scenario s; ``state`` a zeroed
    ``_STATE`` (1,) array (the caller's reference keeps it alive: X's arrays count no references)."""
    s, q = n % S, n // S
    X = state[0]
    T, ce, ke, est_filter, is_fuzzy, record = st.T, st.camera_every, st.control_every, st.est_filter, st.fuzzy, \
        st.record
    # the named tuples' arrays, taken out once (in the loop they are plain local arrays)
    p0, psi0, gps, speed, head0, yaw_rates = dr.p0, dr.psi0, dr.gps, dr.speed, dr.head0, dr.yaw_rates
    wind, imu_noise, imu_bias, cam_noise, cam_drop, tag_noise = sn
    out_f, out_i, mode_log, rec, rec_b = out.out_f, out.out_i, out.mode_log, out.rec, out.rec_b
    fs, f_ip, f_cons, f_sc, f_tab, f_x, f_y, f_work = _flc_setup(fis, ctl.ip, ctl.op, ctl.cons, ctl.scales, q,
                                                                 is_fuzzy)
    dt, radius = st.dt, st.pad_radius
    dtc = dt * ke
    # vehicle: position, velocity, actual acceleration, velocity-loop integral (3,) m, m/s, m/s^2, m/s^2
    p, v, acc_a, vi = X.p, X.v, X.acc_a, X.vi
    p[0], p[1], p[2] = p0[s, 0], p0[s, 1], p0[s, 2]
    psi, roll, pitch = psi0[s], 0.0, 0.0
    # pad: position m, heading rad, speed m/s, velocity m/s
    pc, pv = X.pc, X.pv
    pc[2] = st.pad_height
    hd, spd = head0[s], speed[s]
    pv[0], pv[1] = spd * math.cos(hd), spd * math.sin(hd)
    # filter (see _kf_update), mission, IMU
    fx, fP, init = X.fx, X.fP, np.zeros(1, dtype=np.bool_)
    mode, t_enter, cov_since, retries = ARM, 0.0, -1.0, 0
    acc_true, att, att_m, acc_m = X.acc_true, X.att, X.att_m, X.acc_m
    # measurement memory (raw errors for the thesis PID), set-points, outcome
    last_meas, raw_t, raw_e, raw_de, ie = -np.inf, -np.inf, X.raw_e, X.raw_de, X.ie
    yaw_e, yaw_de, yaw_t = 0.0, 0.0, -np.inf
    v_sp, r_sp = X.v_sp, 0.0
    done = success = landed = vis_ok = tag_ok = was_lost = False
    offset = t_land = np.nan
    effort, losses, kc = 0.0, 0, 0
    vis_r, tag_r = X.vis_r, X.tag_r
    # scratch
    M, Mm, mom, Pi, sig, zz, e, de, u, tmp = X.M, X.Mm, X.mom, X.Pi, X.sig, X.zz, X.e, X.de, X.u, X.tmp
    g_s, u_max = X.gains, X.u_max
    for i in range(4):
        u_max[i] = ctl.u_max[i]
        for c in range(3):
            g_s[i, c] = ctl.gains[s, i, c]
    n_seg = yaw_rates.shape[1]
    a_h_max = min(st.a_max_xy, GRAVITY * math.tan(st.tilt_max))
    k_lag = 1.0 - math.exp(-dt / st.tau_att)
    for k in range(T):
        t = k * dt
        att[0], att[1], att[2] = roll, pitch, psi  # ---- IMU (camera.imu_measure)
        att_m[0] = att[0] + st.att_noise * imu_noise[s, k, 0]
        att_m[1] = att[1] + st.att_noise * imu_noise[s, k, 1]
        att_m[2] = att[2] + st.yaw_noise * imu_noise[s, k, 2]
        for i in range(3):
            acc_m[i] = acc_true[i] + imu_bias[s, i] + st.accel_noise * imu_noise[s, k, 3 + i]
        if k > 0 and init[0]:
            _kf_predict(fx, fP, acc_m, dt, st.accel_psd)
        if k % ce == 0:  # ---- camera frame: blob vision, AprilTag, filter update, raw error memory
            j = k // ce
            _cam(roll, pitch, psi, M)
            _cam(att_m[0], att_m[1], att_m[2], Mm)
            vis_valid, s_xy, s_z = _vision(st, p, M, Mm, pc, cam_noise, s, j, cam_drop[s, j], mom, Pi, vis_r)
            tag_valid, tag_sig, yaw_rel = _tag(st, p, pc, hd, M, Mm, att[2], tag_noise, s, j, tmp, tag_r)
            vis_ok = vis_valid and not done
            tag_ok = tag_valid and not done
            integrate = (not est_filter) and (mode == APPROACH or mode == LAND)
            raw_t, last_meas = _measured(st, t, vis_ok, tag_ok, s_xy, s_z, tag_sig, fx, fP, init, vis_r, tag_r, sig,
                                         zz, raw_e, raw_de, ie, raw_t, last_meas, integrate)
            if tag_ok:
                if yaw_t > -np.inf:
                    yaw_de = (yaw_rel - yaw_e) / (t - yaw_t)
                yaw_e, yaw_t = yaw_rel, t
        if k % ke == 0:  # ---- control step: mission, guidance, PID / FLC, motor cut-off, record
            cov = math.sqrt(fP[0, 0] ** 2 + fP[1, 0] ** 2 + fP[2, 0] ** 2) if init[0] else np.inf
            tracked = init[0] and (t - last_meas <= st.lost_timeout)
            height = -fx[2]
            prev = mode
            mode, t_enter, cov_since, retries = _mission_step(
                st, mode, t_enter, cov_since, retries, t, tracked, cov, height, math.hypot(fx[0], fx[1]),
                math.sqrt(fx[3] ** 2 + fx[4] ** 2 + fx[5] ** 2), p[2])
            flying = mode == APPROACH or mode == LAND
            if mode == APPROACH and prev != APPROACH:
                ie[0] = ie[1] = ie[2] = ie[3] = 0.0
            _guidance(st, mode, tracked, p, fx, pc, gps, s, v_sp)
            r_sp = 0.0
            if flying:
                _errors(st, mode, est_filter, fx, height, raw_e, raw_de, yaw_e, yaw_de, ie, dtc, e, de)
                if is_fuzzy:
                    _flc(fs, f_ip, f_cons, f_tab, f_sc, e, de, u, f_x, f_y, f_work)
                else:
                    _pid(g_s, st.pid_i_max, e, ie, de, u)
                r_sp, effort = _command(u, u_max, v_sp, effort, dtc)
                h_est = height if est_filter else raw_e[2]
                if mode == LAND and h_est <= st.cutoff and not done:
                    r0, r1, drop = _cutoff_drop(st, p, v, pc, pv)
                    offset, success, landed, done, mode = _touchdown(r0, r1, radius)
                    t_land, t_enter = t + drop, t
            lost_now = flying and (t - last_meas > st.loss_gap)
            losses += 1 if lost_now and not was_lost else 0
            was_lost = lost_now
            done = done or mode == FAILED
            mode_log[kc, n] = mode
            if record:
                _record(rec, rec_b, kc, n, p, pc, fx, init[0], v_sp, att, vis_r, vis_ok, tag_r, tag_ok, cov)
            kc += 1
            if done:
                break
        # ---- physics: vehicle (vehicle.step) and pad (platform.step_pad)
        if not done:
            psi, roll, pitch = _vehicle_step(st, v_sp, r_sp, wind[s, k, 0], wind[s, k, 1], wind[s, k, 2], a_h_max,
                                             k_lag, p, v, vi, acc_a, acc_true, tmp, psi)
        else:
            acc_true[0] = acc_true[1] = acc_true[2] = 0.0
        hd = _pad_step(dt, yaw_rates[s, min(int(t / st.seg_dt), n_seg - 1)], hd, spd, pc, pv)
        if mode == LAND and not done and p[2] - st.gear - pc[2] <= 0.0:
            offset, success, landed, done, mode = _touchdown(p[0] - pc[0], p[1] - pc[1], radius)
            t_land, t_enter = t + dt, t + dt
    if not done:
        mode = FAILED
        mode_log[kc - 1, n] = FAILED
    _store(out_f, out_i, mode_log, n, kc, mode, offset, t_land, effort, success, landed, losses, retries)


@nb.njit(cache=True)
def _new_state():
    """A zeroed ``_STATE`` (1,) array: its record [0] is one run's state (a function of its own: numba's parfor
    pass cannot turn ``np.zeros`` of a record dtype inside the prange)."""
    return np.zeros(1, dtype=_STATE)


@nb.njit(cache=True, parallel=True)
def run_batch(N, S, st, dr, sn, ctl, fis, out):
    """All N = P S runs, one per prange iteration: ``st`` ``KernelSettings``, ``dr`` ``KernelDraws``, ``sn``
    ``sim.SensorDraws``, ``ctl``
    ``KernelControl``, ``fis`` the FLC axis FIS's ``FastFis``, ``out`` ``KernelOutputs`` (filled)."""
    for n in nb.prange(N):
        _run(n, S, st, dr, sn, ctl, fis, out, _new_state())
