# The two-cart flexible system of thesis chapter 2: plant (eqs 2.1-2.2), the hand-tuned FIS (section 2.3,
# table 2.1), the 7-gene reduction (section 2.4.1) and the thesis's GA (sections 2.4.2-2.4.4).
#
#   gfstool simulate specs/cart.yaml                  # hand-tuned FIS beside table 2.2
#   gfstool tune specs/cart.yaml                      # GA + valley polish, 870 evaluations (table 2.3)
#   gfstool tune specs/cart.yaml --set ga.thesis=true # the thesis's 20 x 50 GA
#   gfstool simulate specs/cart.yaml --set plant.params.m1=4 --set plant.params.m2=16
#   python scripts/table_2_4.py                       # table 2.4 (four mass cases)
#   gfstool simulate specs/cart.yaml --set validation=null   # without the held-out plants
#
# Every number of the plant is a param, so `--set plant.params.m1=4` reaches the dynamics, the horizon, the wall
# and the rigid-body limit alike. See docs/cart.md.
case: cart
name: cart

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
  method: dop853      # continuous-time control (controller in every stage); zoh / rk4 for comparison
  rtol: 1.0e-10
  atol: 1.0e-10
  t_end: horizon
  exact_hold: true    # while the FIS output is constant (bang-bang phases), exact steps of the linear plant
  tail: linear        # once the loop is quiet (|dx/dt| < tail_quiet), the rest in closed form (docs/cart.md)
  tail_quiet: 1.0e-6

cart:
  wall: L             # param holding the wall position (m)
  band: 1.0           # t_f: cart 2 stays within this distance of the wall afterwards (m)
  breach_tolerance: 1.0e-3   # m past the wall before a run counts as a failure (the hand-tuned FIS touches it)
  time_scale: 100.0   # J = t_f / time_scale + position_weight * |L - x2(t_end)|
  position_weight: 2.0
  masses: [m1, m2]    # params summed into M for the rigid-body limit
  force_max: F_max

# Hand-tuned FIS (section 2.3; table 2.1 prints only "Positive" in the Far row: Positive for all velocities).
# Inputs: cart 2's position x2 (m) and velocity v2 (m/s); output: the force F (N) on cart 2. The force universe
# spans the MFs' extents [-2, 2], so a fully fired Positive (0, 1, 2) has its centroid at 1 N (section 2.3.1).
fis:
  name: cart
  inputs:
    - name: x2
      range: [0, 101]   # wider than VeryClose (99.9, 100, 100.1) so a GA-widened VeryClose is never clipped
      terms:
        - {name: Far, trap: [0, 0, 49.8, 50.1]}
        - {name: Close, trap: [49.8, 50.1, 99.9, 100]}
        - {name: VeryClose, tri: [99.9, 100, 100.1]}
    - name: v2
      range: [-6, 6]
      terms:
        - {name: Negative, trap: [-6, -6, -0.2792, 0]}
        - {name: Zero, tri: [-0.2792, 0, 0.2792]}
        - {name: Positive, trap: [0, 0.2792, 6, 6]}
  outputs:
    - name: F
      range: [-2, 2]
      default: 0
      terms:
        - {name: Negative, tri: [-2, -1, 0]}
        - {name: Zero, tri: [-1, 0, 1]}
        - {name: Positive, tri: [0, 1, 2]}
  exact_centroid: true
  rules:
    #      v2: Negative  Zero      Positive
    grid: [Positive,     Positive, Positive,   # x2 Far
           Positive,     Zero,     Negative,   # x2 Close
           Positive,     Zero,     Negative]   # x2 VeryClose

# The 7-gene reduction (section 2.4.1), gene ranges of section 2.4.2; the individual is
# [iTrap1, center, iTriBase1, iTrap2, iTriBase2, oTrap, oTriBase]. Erratum: force Zero is printed
# [(0 - oTriBase), 0, (1 + oTriBase)]; the symmetric reading is the intended one. Force Negative/Positive
# become trapezoids (4 points). initial: generation 0 is seeded with the hand-tuned genes (docs/genome.md).
genome:
  genes:
    iTrap1: [0.05, 1]
    center: [45, 55]
    iTriBase1: [0.05, 1]
    iTrap2: [0.05, 2]
    iTriBase2: [0.05, 2]
    oTrap: [0.05, 0.95]
    oTriBase: [0.05, 1]
  terms:
    x2.Far: [0, 0, center - iTrap1, center + iTrap1]
    x2.Close: [center - iTrap1, center + iTrap1, 99.9, 100]
    x2.VeryClose: [100 - iTriBase1, 100, 100 + iTriBase1]
    v2.Negative: [-6, -6, 0 - iTrap2, 0]
    v2.Zero: [0 - iTriBase2, 0, 0 + iTriBase2]
    v2.Positive: [0, 0 + iTrap2, 6, 6]
    F.Negative: [-2, -1 - oTrap, -1 + oTrap, 0]
    F.Zero: [0 - oTriBase, 0, oTriBase]
    F.Positive: [0, 1 - oTrap, 1 + oTrap, 2]
  initial: true

# The thesis's GA (sections 2.4.2-2.4.4): 20 = 3 elites + 10 BLX children + 5 mutants + 2 immigrants,
# parents = elites + 7 tournament (k = 3) winners, adaptive BLX-alpha, non-uniform mutation (b = 1.5) of 2
# genes, 50 generations: the budget, 20 + 50 x 17 = 870 evaluations.
# As shipped, that budget is spent differently (docs/cart.md "Seed studies"): the GA with Deb's feasibility
# rules for the first 20 % (9 generations), then the valley polish for the rest (a pattern search whose every
# trial point is moved back onto the floor of J's narrow valley along the gene J is most sensitive to).
# `--set ga.thesis=true` is the thesis's GA exactly (death penalty, no polish: seed 5 gives J 0.3225653).
ga:
  population: 20
  composition: {elites: 3, crossover: 10, mutated: 5, immigrants: 2}
  selection: {type: tournament, k: 3}
  crossover: {type: blx_alpha, alpha: null}
  mutation: {type: non_uniform, b: 1.5, genes: 2}
  termination: {generations: 50}
  # seed 5: the thesis GA's seed from its 10-seed study (3 of 10 seeds reach J <= 0.3231); as shipped,
  # every seed of 1-20 does (docs/cart.md)
  seed: 5
  constraints: feasibility
  polish: {method: valley, fraction: 0.8}

# Held-out plants (issue 13 item 5; docs/cart.md "Held-out plants"): the optimizer trains on the nominal plant
# above alone (the thesis's training set and cost, unchanged); after the tune, and in simulate, the FIS runs
# once on each of these plants (the trained plant with the params given) and the report shows J, t_f and the
# breach per plant and the mean / worst / CVaR over them. They are the uncertainties of the ACC benchmark the
# thesis's problem extends (section 2.1: "robust to uncertain masses and spring constants"): the spring
# constant over the benchmark's range (Wie and Bernstein, ACC 1990/1992: 0.5 <= k <= 2 x nominal) and at +-20 %,
# each cart's mass at +-10 %.
validation:
  alpha: 0.25          # CVaR: the mean of the worst 25 % (2 of the 8 plants)
  scenarios:
    K_half: {params: {K: 125.0}}
    K_low: {params: {K: 200.0}}
    K_high: {params: {K: 300.0}}
    K_double: {params: {K: 500.0}}
    m1_light: {params: {m1: 0.9}}
    m1_heavy: {params: {m1: 1.1}}
    m2_light: {params: {m2: 1.8}}
    m2_heavy: {params: {m2: 2.2}}
