# Two-cart flexible system of thesis section 2.2 (eqs 2.1-2.2): cart 1 (m1) and cart 2 (m2) joined by a
# spring K, the force F on cart 2, |F| <= F_max, both at rest at 0, the wall at L, horizon 500 s.
# Every number is a param, so that `--set plant.params.m1=4` style overrides reach the plant, the horizon,
# the wall and the rigid-body limit alike. See docs/cart.md.
plant:
  type: ode
  states: [x1, x2, v1, v2]
  inputs: [F]
  params: {m1: 1.0, m2: 2.0, K: 250.0, L: 100.0, F_max: 1.0, horizon: 500.0}
  derivatives:
    x1: v1
    x2: v2
    v1: K / m1 * (x2 - x1)
    v2: K / m2 * (x1 - x2) + F / m2
  saturation: {F: [-F_max, F_max]}
  initial: {x1: 0, x2: 0, v1: 0, v2: 0}
sim:
  method: dop853      # continuous-time control; zoh (sampled at dt) and rk4 (fixed dt) for comparison
  rtol: 1.0e-10
  atol: 1.0e-10
  t_end: horizon
cart:
  wall: L             # param holding the wall position (m)
  band: 1.0           # t_f: cart 2 stays within this distance of the wall afterwards (m)
  breach_tolerance: 1.0e-3   # m past the wall before a run counts as a failure (the hand-tuned FIS touches it)
  time_scale: 100.0   # J = t_f / time_scale + position_weight * |L - x2(t_end)|
  position_weight: 2.0
  masses: [m1, m2]    # params summed into M for the rigid-body limit
  force_max: F_max
