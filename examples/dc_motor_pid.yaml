# DC motor position servo with a load torque step, under a plain discrete PID (gfstool case: ode,
# controller type pid; docs/ode_case.md). The baseline for examples/dc_motor_fuzzy_pid.yaml: the same plant,
# scenarios, cost and error channel, with the fixed gains of that FIS's centre (|e|, |de| small).
#   gfstool simulate examples/dc_motor_pid.yaml
case: ode
name: dc_motor_pid
description: DC motor, 1 rad step then a load torque step at 0.25 s, 24 V supply, 1 kHz discrete PID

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

controller:
  type: pid
  kp: 40.0                        # V/rad
  ki: 400.0                       # V/(rad s)
  kd: 0.5                         # V s/rad
  errors:
    e:                            # e = r - theta (cost.output); de, ie its rate and integral
      derivative: measurement     # de = -d theta/dt filtered: no derivative kick at the reference step
      n_filter: 500.0             # rad/s: de through 500 / (s + 500) (time constant 2 ms)
      anti_windup: clamp          # stop integrating while V saturates and the integral would push further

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
