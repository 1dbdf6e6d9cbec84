# Two satellites whose names are not FMI identifiers, one link with zero delay (the network's
# direct feedthrough) and none the other way (a receiver with no senders).
name: pair-hyphen
satellites:
  - name: sat-a
    J0: [[10, 0, 4], [0, 15, 0], [4, 0, 20]]
    sigma0: [0.2, 0.2, -0.2]
    omega0: [0.05, -0.03, 0.07]
  - name: b_2
    J0: [[12, 1, 0.5], [1, 14, 3], [0.5, 3, 22]]
    sigma0: [0.3, 0.2, 0.3]
    omega0: [0.02, -0.06, 0.03]
controller: {a: 0.6, b: 0.8, alpha: 5/7, d0: 0.02, u_max: 1.0, manifold: lsm}
reference:
  sigma0: [-0.5, -0.4, 0.3]
  omega: {amplitude: [0.1, 0.1, -0.1], period: [40, 50, 60], phase: [0, pi/2, 0]}
network:
  links:
    - {from: sat-a, to: b_2, delay: 0, k_i: 6, k_j: 4, k_s: 0.04}
simulation: {t_end: 1, h: 0.01, substeps: 2}
