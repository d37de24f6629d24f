# Precision landing (thesis chapter 4): vehicle, pad, camera, filter, mission, scenarios, controllers.
# Units: m, s, rad, m/s, m/s^2; see docs/landing.md for every equation and choice.
# Load with gfstool.landing.spec.load_landing("specs/landing.yaml").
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
