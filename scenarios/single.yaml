# One satellite alone: sat1 of scenarios/paper.yaml (Liang, Sun, Wang 2013, Scenario 1)
# tracking the paper's reference, with no network (no links: the coordination inputs
# K, S, Phi stay 0). The interop tests (tests/interop/) run this closed loop in
# libcosim and Ecos and compare it with swarm-run; docs/other-tools.md.
name: single
description: >-
  sat1 of the paper's Scenario 1 alone (no links), 20 s: reference + controller +
  dynamics, the loop other FMI tools reproduce.

satellites:
  - name: sat1
    J0: [[10, 0, 4], [0, 15, 0], [4, 0, 20]]
    dJ: {scale: 0.3}
    sigma0: [0.2, 0.2, -0.2]
    omega0: [0.45, -0.43, 0.77]
    disturbance: [0.12, -0.16, 0.12]

controller:
  manifold: fsm
  a: 0.6
  b: 0.8
  alpha: 5/7
  eps: 1.0e-4
  d0: auto
  u_max: 1.0
  boundary_layer: 0

reference:
  sigma0: [-0.5, -0.4, 0.3]
  omega:
    amplitude: [0.1, 0.1, -0.1]
    period: [40, 50, 60]
    phase: [0, pi/2, 0]

network:
  links: []

simulation:
  t_end: 20
  h: 0.01
  substeps: 1
  log_every: 1
  seed: 0
  tolerances_deg: [1, 0.1, 0.01]

output:
  path: null
