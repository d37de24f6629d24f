# F-4 Phantom pitch-attitude hold (thesis chapter 3; Bossert & Cohen, AIAA 2002-4646, table 1).
# Every plant is elevator command (deg) -> pitch angle theta (deg) and already includes the actuator 10/(s + 10).
case: f4
description: F-4 pitch attitude hold, unit-step (1 deg) reference, unity feedback

settings:
  dt: 0.003            # s; the author's C code updated the controller every 15 s / 5000 steps
  horizon: 15.0        # s; the root-locus check needs ~60 s (Ts ~ 23.5 s): override with horizon=60
  reference: 1.0       # deg, step at t = 0
  divergence_bound: 1000.0   # deg; |theta| above this counts as diverged (the C code's kick-out)

conditions:
  approach:
    type: linear
    description: sea level, M 0.26 (design condition)
    tf:
      num: [3361, 1357, 102.2]
      # Table 3.1 drops the s^3 term; corrected from Bossert & Cohen table 1 (the thesis's own code uses it).
      den: [230.6, 2508, 2161, 1406, 63.04, 32.01]
  degraded:
    type: linear
    description: approach with 50 % less C_m_alpha and C_m_q (open-loop unstable phugoid)
    tf:
      num: [3361, 1372, 105]
      den: [230.6, 2472, 1731, 744.8, 36.92, 16]
  subsonic:
    type: linear
    description: subsonic cruise, 35,000 ft, M 0.9
    tf:
      num: [9.99e4, 5.105e4, 623.4]
      den: [877.6, 9884, 1.82e4, 7.114e4, -61.19, -114.1]
  supersonic:
    type: linear
    description: supersonic cruise, 55,000 ft, M 1.8
    tf:
      num: [1.3e5, 2.183e4, -31.29]
      den: [1742, 1.83e4, 3.553e4, 2.677e5, 1247, 123.9]

controllers:
  root_locus:
    type: gain
    k: 0.5
    description: unity feedback through a pure gain (table 3.2's root-locus rows)
  pid_bossert:
    type: pid
    kp: 5.80
    ki: 0.47
    kd: 2.85
    anti_windup: clamp   # inactive: no actuator limits are given for the F-4
    description: Bossert & Cohen's gains as a plain unity-feedback PID (their loop also had an inner pitch-rate loop)

costs:
  original:            # the thesis's first cost: settling time only
    terms: {Ts: 1}
  modified:            # Ts + 3 overshoot + Tr + Tp, overshoot as a fraction (the C code's os = max/xf - 1)
    terms: {Ts: 1, overshoot_frac: 3, Tr: 1, Tp: 1}

pid_ga:                # PID gains as three genes, bounds = the fuzzy-PID output scaling (Kp 20y, Ki 5y, Kd 10y)
  bounds: {kp: [0, 20], ki: [0, 5], kd: [0, 10]}
  cost: modified
  conditions: [approach]

# To come once gfstool/genome exists: the fuzzy-PID FIS (MIMO or three-FIS arrangement) and its GA section.
