# DC motor position servo with a load torque step, under a fuzzy PID: the FIS-scheduled PID of the F-4 case
# (gfstool.controllers.fuzzy_pid + gfstool.controllers.pid) as a case: ode controller (docs/ode_case.md).
#   gfstool simulate examples/dc_motor_fuzzy_pid.yaml           # the hand-written fuzzy PID
#   gfstool tune examples/dc_motor_fuzzy_pid.yaml -o runs/fpid  # GA: MF widths + gain/normalisation scales
#   gfstool simulate --fis runs/fpid/best.fis                   # the tuned one
#   gfstool simulate examples/dc_motor_pid.yaml                 # the plain PID baseline (same plant, cost)
case: ode
name: dc_motor_fuzzy_pid
description: DC motor, 1 rad step then a load torque step at 0.25 s, 24 V supply, 1 kHz fuzzy PID

plant:
  type: ode
  states: [theta, omega, i]       # shaft angle (rad), speed (rad/s), armature current (A)
  inputs: [V]                     # armature voltage (V)
  params: {R: 2.0, L: 1.0e-3, K: 0.05, J: 5.0e-5, b: 1.0e-5, T_load: 0.0, t_load: 0.25, V_max: 24.0}
  derivatives:
    theta: omega
    omega: (K * i - b * omega - T_load * (t >= t_load)) / J    # the load torque steps on at t_load
    i: (V - R * i - K * omega) / L
  saturation: {V: [-V_max, V_max]}

# V = Kp e + Ki ie + Kd de with (Kp, Ki, Kd) = out_scale * FIS(e / in_scale.e, de / in_scale.de) at every
# 1 kHz sample (gfstool.controllers.pid.scheduled_pid_step; its clamp anti-windup uses the scheduled Ki).
controller:
  type: fuzzy_pid
  errors:
    e:                            # e = r - theta (cost.output); de, ie its rate and integral
      derivative: measurement     # de = -d theta/dt filtered: no derivative kick at the reference step
      n_filter: 500.0             # rad/s: de through 500 / (s + 500) (time constant 2 ms)
      anti_windup: clamp          # stop integrating while V saturates and the integral would push further
  in_scale: {e: "1.0 / ke", de: "50.0 / kde"}            # rad, rad/s: the FIS sees e / 1 rad, de / 50 rad/s
  out_scale: {Kp: "80 * kp", Ki: "800 * ki", Kd: "1.0 * kd"}   # V/rad, V/(rad s), V s/rad at FIS output 1

reference: {step: 1.0}           # rad
sim: {method: rk4, dt: 1.0e-4, horizon: 0.5, control_dt: 1.0e-3}

cost:
  output: theta
  terms: {iae: 10.0, overshoot: 1.0, settling_time: 1.0, effort: 0.001}
  band: 0.02
  bounds: {i: 40.0, omega: 1000.0}

scenarios:
  nominal: {}
  loaded: {params: {T_load: 0.03}}               # 0.03 N m from 0.25 s (0.6 A, 1.2 V to hold)
  heavy: {params: {J: 1.0e-4, T_load: 0.03}}     # and twice the inertia

# Gains in [0, 1] x out_scale. Near the set point (e, de in Z) every gain is M = 0.5: Kp 40, Ki 400,
# Kd 0.5, the gains of examples/dc_motor_pid.yaml; far from it Kp is larger and Ki small (less windup).
fis:
  name: dc_motor_gains
  type: mamdani
  and: min
  implication: min
  aggregation: max
  defuzzification: centroid
  inputs:
    - name: e
      range: [-1, 1]
      terms:
        - {name: N, tri: [-1, -1, 0]}
        - {name: Z, tri: [-1, 0, 1]}
        - {name: P, tri: [0, 1, 1]}
    - name: de
      range: [-1, 1]
      terms:
        - {name: N, tri: [-1, -1, 0]}
        - {name: Z, tri: [-1, 0, 1]}
        - {name: P, tri: [0, 1, 1]}
  outputs:
    - name: Kp
      range: [0, 1]
      terms: &gain_terms
        - {name: S, tri: [0, 0, 0.5]}
        - {name: M, tri: [0, 0.5, 1]}
        - {name: B, tri: [0.5, 1, 1]}
    - name: Ki
      range: [0, 1]
      terms: *gain_terms
    - name: Kd
      range: [0, 1]
      terms: *gain_terms
  rules:
    grid:                         # e slowest (N, Z, P), de fastest (N, Z, P)
      Kp: [B, B, B,
           M, M, M,
           B, B, B]
      Ki: [S, S, S,
           M, M, M,
           S, S, S]
      Kd: [M, M, M,
           B, M, B,
           M, M, M]

genome:
  genes:
    ez: [0.2, 1.8]                # half-width of e's Z; N and P overlap it by the same amount
    dz: [0.2, 1.8]                # the same for de
  terms:
    e.N: [-1, -1, -1 + ez]
    e.Z: [-ez, 0, ez]
    e.P: [1 - ez, 1, 1]
    de.N: [-1, -1, -1 + dz]
    de.Z: [-dz, 0, dz]
    de.P: [1 - dz, 1, 1]
  scales:
    ke: [0.25, 4.0]               # FIS input normalisation of e and de
    kde: [0.25, 4.0]
    kp: [0.25, 2.0]               # gain ranges
    ki: [0.1, 2.0]
    kd: [0.25, 3.0]
  initial: true

ga:
  population: 20
  termination: {generations: 20}
  seed: 1
