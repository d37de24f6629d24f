# Precision landing (thesis chapter 4): simulation, Monte Carlo evaluation and GA tuning of the FLC.
# Units: m, s, rad, m/s, m/s^2; see docs/landing.md for every equation and choice.
#   gfstool simulate specs/landing.yaml [--json] [--fis runs/.../best.fis]
#   gfstool tune specs/landing.yaml
# The simulation alone: gfstool.cases.landing.load_landing("specs/landing.yaml", key="landing").
case: landing
name: landing
landing:
  vehicle: {diagonal: 0.45, tau_xy: 0.35, tau_z: 0.25, ki_xy: 1.0, ki_z: 1.0, tau_att: 0.08, a_max_xy: 5.0, a_max_up: 4.0,
    a_max_down: 3.0, tilt_max: 0.61, v_max_xy: 3.0, v_max_up: 2.0, v_max_down: 1.0, yaw_rate_max: 1.0, k_drag: 0.3,
    i_max: 2.0}
  pad: {radius: 0.255, height: 0.33, tag_size: 0.16}
  camera: {width: 320, height: 240, hfov: 0.7557, rate: 30.0, pixel_noise: 0.5, min_area: 30.0, dropout: 0.03, tag_range: 1.5,
    tag_noise: 0.01, tag_noise_rel: 0.5, tag_yaw_noise: 0.02}
  imu: {att_noise: 0.0087, yaw_noise: 0.017, accel_noise: 0.15, accel_bias: 0.03, gyro_noise: 0.01}
  filter: {accel_psd: 0.05, v0: 1.0, gate: 5.0}
  mission: {arm_time: 1.0, search_alt: 6.0, wp_gain: 0.8, wp_speed: 2.0, cov_enter: 0.01, cov_hold: 0.5, seek_timeout: 40.0,
    approach_alt: 1.5, prox_xy: 0.1, prox_v: 0.25, land_target: -0.2, cutoff: 0.25, lost_timeout: 1.0, cov_abort: 0.25,
    commit_alt: 0.6, max_retries: 3, t_max: 90.0}
  rates: {dt: 0.016666666666666666, camera_every: 2, control_every: 3, gear: 0.1, loss_gap: 0.2}
  scenarios:
    static:
      motion: {kind: static, speed: 0.1, heading: null, speed_max: 0.3, turns: true, turn_rate_max: 0.1, turn_interval: 5.0}
      wind_mean: [0.0, 0.0, 0.0]
      gust_std: 0.0
      gust_tau: 2.0
      start_dist: [4.0, 8.0]
      gps_error: 0.5
    moving:
      motion: {kind: straight, speed: 0.1, heading: null, speed_max: 0.3, turns: true, turn_rate_max: 0.1, turn_interval: 5.0}
      wind_mean: [0.0, 0.0, 0.0]
      gust_std: 0.0
      gust_tau: 2.0
      start_dist: [4.0, 8.0]
      gps_error: 0.5
    uncertain:
      motion: {kind: uncertain, speed: 0.1, heading: null, speed_max: 0.3, turns: true, turn_rate_max: 0.1, turn_interval: 5.0}
      wind_mean: [0.5, 0.0, 0.0]
      gust_std: 0.5
      gust_tau: 2.0
      start_dist: [4.0, 8.0]
      gps_error: 0.5
  pid:
    static:
    - [2.1, 0.015, 0.2]
    - [2.1, 0.015, 0.2]
    - [0.8, 0.0, 0.1]
    - [0.8, 0.0, 0.05]
    moving:
    - [1.8, 0.012, 0.02]
    - [1.8, 0.012, 0.02]
    - [0.8, 0.0, 0.1]
    - [0.8, 0.0, 0.05]
    u_max: [3.0, 3.0, 1.0, 1.0]
    i_max: 2.0
    estimate: raw
  fuzzy:
    scales:
    - [1.0, 1.0, 1.5]
    - [1.0, 1.0, 1.5]
    - [1.0, 1.0, 1.0]
    - [0.5, 1.0, 0.5]
    input_mfs:
    - [-1.0, -1.0, 0.0]
    - [-1.0, -0.25, 0.0]
    - [-0.5, 0.0, 0.5]
    - [0.0, 0.25, 1.0]
    - [0.0, 1.0, 1.0]
    output_mfs:
    - [-1.0, -1.0, 0.0]
    - [-1.0, -0.125, 0.0]
    - [-0.5, 0.0, 0.5]
    - [0.0, 0.125, 1.0]
    - [0.0, 1.0, 1.0]
    u_max: [3.0, 3.0, 1.0, 1.0]
    estimate: filter
  cost: {fail: 3.0, w_time: 0.5, w_effort: 0.01}

# gfstool simulate: N seeded runs per scenario kind, both controllers
evaluation:
  kinds: [static, moving, uncertain]
  seeds: {start: 1, count: 50}

# gfstool tune: the reduced genome (gfstool.genome templates on the one-axis FIS error, rate -> u, all in
# [-1, 1] before scaling). Each group's axes share its genes. Symmetric triangles per variable v:
#   N = (-1, -1, -v_f), SN = (-1, -v_p, 0), Z = (-v_z, 0, v_z), SP = (0, v_p, 1), P = (v_f, 1, 1)
# (the hand-tuned FLC is v_p = 0.25 (u: 0.125), v_z = 0.5, v_f = 0), plus the scaling factors.
# yaw is not tuned (the yaw at touchdown is irrelevant, thesis 4.3). The training seeds are FIXED for the
# whole run (every individual and generation sees the same scenarios: elites' carried costs stay exact);
# after the tune the FLC is evaluated on the disjoint held-out seeds against the hand-tuned FLC and the PID.
tuning:
  kinds: [static, moving, uncertain]
  train_seeds: {start: 100001, count: 16}
  heldout_seeds: {start: 1, count: 50}
  tail_weight: 0.5        # cost += tail_weight * mean over kinds of the 95th percentile of offset / radius
  tail_quantile: 0.95
  groups:
    xy:
      axes: [x, y]
      genome:
        genes:
          error_p: [0.02, 0.95]
          error_z: [0.05, 1.0]
          error_f: [-0.5, 0.8]
          rate_p: [0.02, 0.95]
          rate_z: [0.05, 1.0]
          rate_f: [-0.5, 0.8]
          u_p: [0.02, 0.95]
          u_z: [0.05, 1.0]
          u_f: [-0.5, 0.8]
        terms:
          error.N: [-1, -1, "-error_f"]
          error.SN: [-1, "-error_p", 0]
          error.Z: ["-error_z", 0, "error_z"]
          error.SP: [0, "error_p", 1]
          error.P: ["error_f", 1, 1]
          rate.N: [-1, -1, "-rate_f"]
          rate.SN: [-1, "-rate_p", 0]
          rate.Z: ["-rate_z", 0, "rate_z"]
          rate.SP: [0, "rate_p", 1]
          rate.P: ["rate_f", 1, 1]
          u.N: [-1, -1, "-u_f"]
          u.SN: [-1, "-u_p", 0]
          u.Z: ["-u_z", 0, "u_z"]
          u.SP: [0, "u_p", 1]
          u.P: ["u_f", 1, 1]
        scales: {k_e: [0.1, 5.0], k_de: [0.05, 5.0], k_u: [0.2, 3.0]}
        initial: true
    z:
      axes: [z]
      genome:
        genes:
          error_p: [0.02, 0.95]
          error_z: [0.05, 1.0]
          error_f: [-0.5, 0.8]
          rate_p: [0.02, 0.95]
          rate_z: [0.05, 1.0]
          rate_f: [-0.5, 0.8]
          u_p: [0.02, 0.95]
          u_z: [0.05, 1.0]
          u_f: [-0.5, 0.8]
        terms:
          error.N: [-1, -1, "-error_f"]
          error.SN: [-1, "-error_p", 0]
          error.Z: ["-error_z", 0, "error_z"]
          error.SP: [0, "error_p", 1]
          error.P: ["error_f", 1, 1]
          rate.N: [-1, -1, "-rate_f"]
          rate.SN: [-1, "-rate_p", 0]
          rate.Z: ["-rate_z", 0, "rate_z"]
          rate.SP: [0, "rate_p", 1]
          rate.P: ["rate_f", 1, 1]
          u.N: [-1, -1, "-u_f"]
          u.SN: [-1, "-u_p", 0]
          u.Z: ["-u_z", 0, "u_z"]
          u.SP: [0, "u_p", 1]
          u.P: ["u_f", 1, 1]
        scales: {k_e: [0.1, 5.0], k_de: [0.05, 5.0], k_u: [0.2, 2.0]}
        initial: true

ga:
  population: 20
  termination: {generations: 25}
  seed: 1
