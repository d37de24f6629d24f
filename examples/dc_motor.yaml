# DC motor position servo, written only in YAML and tuned end to end (gfstool case: ode; docs/ode_case.md).
#   gfstool simulate examples/dc_motor.yaml          # the hand-written PD-like FIS: metrics and cost
#   gfstool tune examples/dc_motor.yaml -o runs/dc   # GA: MF points + input/output scaling genes
#   gfstool simulate --fis runs/dc/best.fis          # the tuned controller (scales from the best.fis header)
#   gfstool plot runs/dc                             # responses before/after, MF partitions, GA history
case: ode
name: dc_motor
description: armature-controlled DC motor, 1 rad step of the shaft angle, 24 V supply, 1 kHz digital FIS

# Armature circuit L di/dt = V - R i - K omega; shaft J domega/dt = K i - b omega - T_load.
# A small 24 V brushed servo motor with its load (SI units; K is both the torque and the back-EMF constant).
plant:
  type: ode
  states: [theta, omega, i]       # shaft angle (rad), speed (rad/s), armature current (A)
  inputs: [V]                     # armature voltage (V)
  params:
    R: 2.0                        # armature resistance (ohm)
    L: 1.0e-3                     # armature inductance (H): electrical time constant L/R = 0.5 ms
    K: 0.05                       # torque constant (N m/A) = back-EMF constant (V s/rad)
    J: 5.0e-5                     # rotor + load inertia (kg m^2): mechanical time constant J R / K^2 = 40 ms
    b: 1.0e-5                     # viscous friction (N m s/rad)
    T_load: 0.0                   # constant load torque (N m)
    V_max: 24.0                   # supply voltage (V): the drive saturates at +-V_max (stall current 12 A)
  derivatives:
    theta: omega
    omega: (K * i - b * omega - T_load) / J
    i: (V - R * i - K * omega) / L
  saturation: {V: [-V_max, V_max]}
  initial: {theta: 0, omega: 0, i: 0}

# Normalised PD-like FIS: e = Ge (r - theta) and de = -Gd omega in [-1, 1] (clipped), V = Gu u.
# Ge = 2 /rad (|error| >= 0.5 rad saturates e), Gd = 1/150 s/rad, Gu = V_max: near the origin about
# V = 48 (r - theta) - 0.16 omega, i.e. an underdamped loop (zeta ~ 0.35) that also saturates the drive.
# ke, kd, ku are the genome's scaling genes (1 for the hand-written controller).
controller:
  gains: {Ge: 2.0, Gd: 0.0066666667, Gu: 24.0}
  inputs:
    e: ke * Ge * (r - theta)
    de: -kd * Gd * omega
  outputs:
    V: ku * Gu * u

reference: {step: 1.0, at: 0.0}  # rad

# exact: the plant is linear and the FIS sampled, so between samples the motor is solved in closed form
# (docs/ode_case.md, "method: exact"): the hand-written FIS's J is 7e-9 from solve_ivp at 1e-12, rk4's (0.1 ms) 3e-5
sim:
  method: exact
  dt: 1.0e-4                      # s: the fixed step of --set sim.method=rk4 (5 steps per L/R); exact needs none
  horizon: 0.4                    # s
  control_dt: 1.0e-3              # s: the FIS runs at 1 kHz, zero-order hold

# cost per scenario: 10 IAE (rad s) + overshoot (fraction of the step) + settling time (s, 2 % band)
# + 1e-3 effort (V s); a current above 40 A or a speed above 1000 rad/s is a failure (cost +inf).
cost:
  output: theta
  terms: {iae: 10.0, overshoot: 1.0, settling_time: 1.0, effort: 0.001}
  band: 0.02
  aggregate: mean
  bounds: {i: 40.0, omega: 1000.0}

scenarios:
  nominal: {}
  heavy: {params: {J: 1.0e-4}}    # twice the inertia: the controller must work for both

# held-out scenarios: never seen by the GA, reported after the tune (per scenario, mean, worst, CVaR of the
# worst alpha share); disjoint from the training scenarios above
validation:
  alpha: 0.5
  scenarios:
    light: {params: {J: 3.0e-5}}
    loaded: {params: {T_load: 0.01}}                # 0.2 A of load current
    heavy_loaded: {params: {J: 1.0e-4, T_load: 0.01}}
    stiff_bearing: {params: {b: 1.0e-4}}            # ten times the viscous friction

fis:
  name: dc_motor_pd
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
    - name: u
      range: [-1, 1]
      terms:
        - {name: NB, tri: [-1, -1, -0.5]}
        - {name: NS, tri: [-1, -0.5, 0]}
        - {name: Z, tri: [-0.5, 0, 0.5]}
        - {name: PS, tri: [0, 0.5, 1]}
        - {name: PB, tri: [0.5, 1, 1]}
  rules:
    grid:                         # e slowest (N, Z, P), de fastest: u ~ e + de
      u: [NB, NS, Z,
          NS, Z, PS,
          Z, PS, PB]

genome:
  genes:
    ez: [0.2, 1.8]                # half-width of e's Z; N and P overlap it by the same amount
    dz: [0.2, 1.8]                # the same for de
    us: [0.1, 0.9]                # centre of the output's PS (NS at -us)
  terms:
    e.N: [-1, -1, -1 + ez]
    e.Z: [-ez, 0, ez]
    e.P: [1 - ez, 1, 1]
    de.N: [-1, -1, -1 + dz]
    de.Z: [-dz, 0, dz]
    de.P: [1 - dz, 1, 1]
    u.NS: [-1, -us, 0]
    u.PS: [0, us, 1]
  scales:
    ke: [0.25, 4.0]
    kd: [0.25, 4.0]
    ku: [0.25, 1.5]
  initial: true

ga:
  population: 20
  termination: {generations: 20}
  seed: 1
