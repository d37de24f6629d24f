# The thesis's 7-gene reduction of the two-cart FIS (section 2.4.1), gene ranges of section 2.4.2.
# The individual is [iTrap1, center, iTriBase1, iTrap2, iTriBase2, oTrap, oTriBase], in that order.
# Erratum: force Zero is printed [(0 - oTriBase), 0, (1 + oTriBase)]; the symmetric reading is the intended
# one (see /work/shared/thesis-notes.md). Force Negative/Positive become trapezoids (4 points). To be merged
# into specs/cart.yaml beside its fis: section; see docs/genome.md.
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
    # position x2 (m)
    x2.Far: [0, 0, center - iTrap1, center + iTrap1]
    x2.Close: [center - iTrap1, center + iTrap1, 99.9, 100]
    x2.VeryClose: [100 - iTriBase1, 100, 100 + iTriBase1]
    # velocity v2 (m/s)
    v2.Negative: [-6, -6, 0 - iTrap2, 0]
    v2.Zero: [0 - iTriBase2, 0, 0 + iTriBase2]
    v2.Positive: [0, 0 + iTrap2, 6, 6]
    # force F (N)
    F.Negative: [-2, -1 - oTrap, -1 + oTrap, 0]
    F.Zero: [0 - oTriBase, 0, oTriBase]
    F.Positive: [0, 1 - oTrap, 1 + oTrap, 2]
  initial: true
