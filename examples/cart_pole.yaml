# Inverted pendulum on a cart, written only in YAML: a 2-input FIS on the pole (angle, rate) catches the pole
# from a 0.2 rad (11.5 deg) tilt without swinging through (gfstool case: ode; docs/ode_case.md).
#   gfstool simulate examples/cart_pole.yaml
#   gfstool tune examples/cart_pole.yaml -o runs/cp && gfstool plot runs/cp
# The FIS sees the pole angle shifted by the cart speed (theta + Gv v: the pole is made to lean against the
# cart's motion, which brakes the cart); the cart position is not controlled, the cost charges the cart's
# peak speed (max_abs.v) and the track ends at |x| = 5 m (a failure).
case: ode
name: cart_pole
description: inverted pendulum on a cart, point-mass pole, from theta = 0.2 rad at rest, |F| <= 10 N

# theta from the upright, positive in +x; point mass m at the end of a massless rod of length l; no friction.
#   x'' = (F + m sin(theta) (l omega^2 - g cos(theta))) / (M + m sin(theta)^2)
#   theta'' = ((M + m) g sin(theta) - cos(theta) (F + m l omega^2 sin(theta))) / (l (M + m sin(theta)^2))
plant:
  type: ode
  states: [x, v, theta, omega]    # cart position (m), cart speed (m/s), pole angle (rad), pole rate (rad/s)
  inputs: [F]                     # force on the cart (N)
  params:
    M: 1.0                        # cart mass (kg)
    m: 0.1                        # pole mass (kg)
    l: 0.5                        # pole length to its mass (m)
    g: 9.81                       # gravity (m/s^2)
    F_max: 10.0                   # actuator limit (N)
    theta0: 0.2                   # initial tilt (rad)
  derivatives:
    x: v
    v: (F + m * sin(theta) * (l * omega**2 - g * cos(theta))) / (M + m * sin(theta)**2)
    theta: omega
    omega: ((M + m) * g * sin(theta) - cos(theta) * (F + m * l * omega**2 * sin(theta))) / (l * (M + m * sin(theta)**2))
  saturation: {F: [-F_max, F_max]}
  initial: {x: 0, v: 0, theta: theta0, omega: 0}

# e = Gth (theta + Gv v) (saturates at 0.25 rad), de = Gom omega (1 rad/s), F = F_max u: near upright about
# F = 20 (theta + 0.1 v) + 5 omega (N), which stabilises the pole (it needs > (M + m) g = 10.8 N/rad).
controller:
  gains: {Gth: 4.0, Gv: 0.1, Gom: 1.0, Gu: 10.0}
  inputs:
    e: kth * Gth * (theta + kv * Gv * v)
    de: kom * Gom * omega
  outputs:
    F: ku * Gu * u

reference: {step: 0.0}            # upright

sim:
  method: rk4
  dt: 2.0e-3                      # s
  horizon: 3.0                    # s
  control_dt: 1.0e-2              # s: 100 Hz

# overshoot here is how far the pole swings through upright, as a fraction of the 0.2 rad start
cost:
  output: theta
  terms: {iae: 10.0, overshoot: 2.0, settling_time: 1.0, max_abs.v: 0.5, effort: 0.01}
  band: 0.02                      # of the 0.2 rad step: 4 mrad
  bounds: {theta: 1.0, x: 5.0}    # the pole falls past 1 rad, or the cart leaves the 10 m track: cost +inf

scenarios:
  small: {}
  larger: {params: {theta0: 0.3}}
  heavy_pole: {params: {m: 0.3}}

fis:
  name: cart_pole_pd
  type: mamdani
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
    grid:
      u: [NB, NS, Z,
          NS, Z, PS,
          Z, PS, PB]

genome:
  genes:
    ez: [0.2, 1.8]
    dz: [0.2, 1.8]
    us: [0.1, 0.9]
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
    kth: [0.25, 4.0]
    kv: [0.0, 4.0]
    kom: [0.25, 4.0]
    ku: [0.25, 1.5]
  initial: true

ga:
  population: 20
  termination: {generations: 20}
  seed: 1
