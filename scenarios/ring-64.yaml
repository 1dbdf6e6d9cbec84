# 64 satellites on a directed ring: sat_k sends its sliding variable s_k to sat_(k+1), and
# sat64 to sat1. The satellites are generated (docs/scenario-format.md, "Generated swarms"):
# the paper's four nominal inertias, inertia uncertainties and disturbances (Liang, Sun, Wang
# 2013; as in scenarios/paper.yaml) are cycled over sat1..sat64; the initial attitudes are
# uniformly random on SO(3) and the initial rates uniform in +-0.5 rad/s per axis, both drawn
# from `seed`. Controller and reference are the paper's, without the torque limit. Every link
# has the paper's delay shape T12(t) plus 0.1 s per (sender mod 3), and is up 6 s out of
# every 7 s with a phase that depends on the sender.
name: ring-64
description: >-
  64 generated satellites (the paper's four cycled, random initial attitudes) on a directed
  ring with time-varying delays and switching links, no torque limit.

satellites:
  generate:
    count: 64
    name: "sat{i}"
    seed: 64
    J0:
      cycle:
        - [[10, 0, 4], [0, 15, 0], [4, 0, 20]]
        - [[12, 1, 0.5], [1, 14, 3], [0.5, 3, 22]]
        - [[15, 0.8, 2], [0.8, 19, 1], [2, 1, 21]]
        - [[13, 0.4, 0], [0.4, 14, 0.8], [0, 0.8, 18]]
    dJ: {cycle: [{scale: 0.3}, {scale: 0.4}, {scale: 0.25}, {scale: 0.35}]}
    disturbance:
      cycle:
        - [0.12, -0.16, 0.12]
        - [0.14, -0.12, 0.17]
        - [0.11, -0.08, 0.12]
        - [0.09, -0.15, 0.1]
    sigma0: {attitude: uniform}
    omega0: {uniform: {low: [-0.5, -0.5, -0.5], high: [0.5, 0.5, 0.5]}}

controller:
  manifold: fsm
  a: 0.6
  b: 0.8
  alpha: 5/7
  eps: 1.0e-4
  d0: auto
  u_max: null
  boundary_layer: 0

reference:
  sigma0: [-0.5, -0.4, 0.3]
  omega:
    amplitude: [0.1, 0.1, -0.1]
    period: [40, 50, 60]
    phase: [0, pi/2, 0]

network:
  definitions:
    T: 0.8 + 0.5*sin(t/10)*cos(t/5)        # the paper's T12(t), in [0.3, 1.3] s
  topology: {kind: ring}                   # or star | complete | {kind: random, degree: 3, seed: 1}
  link_defaults:
    delay: T + 0.1*mod(j, 3)               # j = the sender's 1-based index
    k_i: 6
    k_j: 4*(mod(t + 0.7*j, 7) <= 6)        # up 6 s of every 7, phase by sender
    k_s: k_j/100

simulation:
  t_end: 30
  h: 0.01
  substeps: 1
  log_every: 10
  seed: 0
  tolerances_deg: [1, 0.1, 0.01]

output:
  path: null
