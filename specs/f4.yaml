# F-4 Phantom pitch-attitude hold (thesis chapter 3; Bossert & Cohen, AIAA 2002-4646, table 1).
# Every plant is elevator command (deg) -> pitch angle theta (deg) and already includes the actuator 10/(s + 10).
case: f4
name: f4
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
    horizon: 60.0        # s; Ts ~ 23.5 s needs a longer simulation than the 15 s default
    description: unity feedback through a pure gain (table 3.2's root-locus rows)
  pid_bossert:
    type: pid
    kp: 5.80
    ki: 0.47
    kd: 2.85
    anti_windup: clamp   # inactive: no actuator limits are given for the F-4
    description: Bossert & Cohen's gains as a plain unity-feedback PID (their loop also had an inner pitch-rate loop)
  pid_ga:
    type: pid_ga         # PID gains as three genes, tuned by the GA (ga: section, same seed) on the same cost
    bounds: {kp: [0, 20], ki: [0, 5], kd: [0, 10]}   # = the fuzzy-PID output scaling (Kp 20y, Ki 5y, Kd 10y)
    conditions: [approach]
    population: 20
    generations: 50
    description: fixed-gain PID tuned by the GA on the approach condition with the selected cost
  fuzzy_pid:
    type: fuzzy_pid      # the fuzzy_pid: section below (the fis: template, or a tuned FIS given with --fis)
    description: FIS gain-scheduled PID (thesis chapter 3)

costs:
  original:            # the thesis's first cost: settling time only
    terms: {Ts: 1}
  modified:            # Ts + 3 overshoot + Tr + Tp, overshoot as a fraction (the C code's os = max/xf - 1)
    terms: {Ts: 1, overshoot_frac: 3, Tr: 1, Tp: 1}


cost: original         # the named cost the GAs minimize: gfstool tune specs/f4.yaml --cost modified

# Fuzzy PID: signals v in (e, e_int, e_der) enter the FIS as (v + 2.5) / 5, outputs y become
# Kp = 20 y, Ki = 5 y, Kd = 10 y (the author's C code). arrangement: mimo uses the fis: below (the thesis
# text's single MIMO FIS). The author's three FISs (e -> Kp, (e, e_int) -> Ki, (e, e_der) -> Kd) are either
# arrangement: three with fis_kp/fis_ki/fis_kd, or (to tune them) this mimo FIS with a rule list in which
# Kp's rules use only e, Ki's only (e, e_int) and Kd's only (e, e_der); see docs/f4.md.
fuzzy_pid:
  arrangement: mimo
  in_offset: 2.5
  in_scale: 5.0
  out_scale: [20.0, 5.0, 10.0]
  anti_windup: clamp

train:                     # docs/f4.md, "Training and held-out conditions"
  conditions: [approach]   # the design condition (the thesis trained on it alone: --set ga.thesis=true)
  family:                  # intermediate flight conditions: monic coefficients base + d (toward - base)
    - {base: approach, toward: degraded, d: [0.5]}
    - {base: approach, toward: subsonic, d: [0.33, 0.67]}
    - {base: subsonic, toward: supersonic, d: [0.33, 0.67]}
  validation: [degraded, subsonic, supersonic]   # held out: reported after the tune (mean, worst, CVaR)
  cvar_alpha: 0.2
  fv_band: 0.02            # constraint violation.fv = max over the training set of max(|FV - 1| - 0.02, 0)

sweep:                     # simulate --sweep degradation=0:1.5:31: coefficients approach + d (degraded - approach)
  base: approach
  toward: degraded

fis:
  name: f4_fuzzy_pid
  type: mamdani
  and: min
  aggregation: sum         # with wtaver: sum_r w_r c_r / sum_r w_r, the C code's weighted mean of centres
  defuzzification: wtaver
  inputs:
    - name: e
      range: [0, 1]
      terms:
        - {name: N, tri: [0, 0, 0.5]}
        - {name: Z, tri: [0, 0.5, 1]}
        - {name: P, tri: [0.5, 1, 1]}
    - name: e_int
      range: [0, 1]
      terms:
        - {name: N, tri: [0, 0, 0.5]}
        - {name: Z, tri: [0, 0.5, 1]}
        - {name: P, tri: [0.5, 1, 1]}
    - name: e_der
      range: [0, 1]
      terms:
        - {name: N, tri: [0, 0, 0.5]}
        - {name: Z, tri: [0, 0.5, 1]}
        - {name: P, tri: [0.5, 1, 1]}
  outputs:
    - name: Kp
      range: [0, 1]
      terms:
        - {name: L, tri: [0, 0, 0.5]}
        - {name: M, tri: [0, 0.5, 1]}
        - {name: H, tri: [0.5, 1, 1]}
    - name: Ki
      range: [0, 1]
      terms:
        - {name: L, tri: [0, 0, 0.5]}
        - {name: M, tri: [0, 0.5, 1]}
        - {name: H, tri: [0.5, 1, 1]}
    - name: Kd
      range: [0, 1]
      terms:
        - {name: L, tri: [0, 0, 0.5]}
        - {name: M, tri: [0, 0.5, 1]}
        - {name: H, tri: [0.5, 1, 1]}
  rules:
    grid:                  # 27 cells, e slowest, then e_int, e_der fastest; the template is a constant PID
      Kp: [M, M, M, M, M, M, M, M, M, M, M, M, M, M, M, M, M, M, M, M, M, M, M, M, M, M, M]
      Ki: [L, L, L, L, L, L, L, L, L, L, L, L, L, L, L, L, L, L, L, L, L, L, L, L, L, L, L]
      Kd: [M, M, M, M, M, M, M, M, M, M, M, M, M, M, M, M, M, M, M, M, M, M, M, M, M, M, M]

genome:
  free: [e, e_int, e_der, Kp, Ki, Kd]   # every MF point is a gene (sorted by the repair)
  rules: true                            # every rule consequent is an integer gene
  initial: true                          # generation 0 holds the template FIS

ga:                      # --set ga.thesis=true: the thesis's GA and training (approach only, no FV constraint)
  population: 20
  termination: {generations: 50}
  seed: 3                # the seed of docs/f4.md's tables (the thesis GA's seed 3 meets its targets)
  constraints: feasibility   # Deb's rules: feasible (FV in the band) beats infeasible
  polish: {method: pattern, fraction: 0.2}   # the last 20 % of the 870 evaluations: pattern search on the best
