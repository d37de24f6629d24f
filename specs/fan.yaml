# The fan controller of thesis section 1.3 (figures 1.2-1.3, table 1.1).
# Thesis string: (0, 0, 55, 65) (55, 65, 75) (65, 75, 100, 100) | (0, 0, 0.25) (0, 0.25, 1) (0.25, 1, 1) [0, 1, 2]
fis:
  name: fan
  inputs:
    - name: temperature
      range: [0, 100]
      terms:
        - {name: Cool, trap: [0, 0, 55, 65]}
        - {name: Warm, tri: [55, 65, 75]}
        - {name: Hot, trap: [65, 75, 100, 100]}
  outputs:
    - name: speed
      range: [0, 1]
      terms:
        - {name: Off, tri: [0, 0, 0.25]}
        - {name: Low, tri: [0, 0.25, 1]}
        - {name: High, tri: [0.25, 1, 1]}
  rules:
    grid: [Off, Low, High]
