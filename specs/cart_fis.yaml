# Hand-tuned two-cart FIS of thesis section 2.3 (table 2.1 rule base, read as Positive in the whole Far row;
# see ../docs/cart.md). Inputs are cart 2's position x2 (m) and velocity v2 (m/s); output the force F (N) on cart 2.
# The force universe spans the MFs' extents [-2, 2] so that a fully fired Positive (0, 1, 2) has its centroid
# at 1 N, as section 2.3.1 describes; the plant saturates |F| <= 1 N.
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
