# Scenario 1 of Liang, Sun, Wang, "Attitude coordination of satellite swarms with
# communication delays", Aircraft Engineering and Aerospace Technology 85/3 (2013).
# Every number below is from the paper's numerical example ("Numerical simulations");
# the model, and the readings taken where the paper is ambiguous, are in docs/model.md; each
# block's comment names the docs/model.md section it follows. Format: docs/scenario-format.md.
name: paper
description: >-
  Scenario 1 of Liang, Sun, Wang (2013): four satellites, constant disturbances,
  inertia uncertainty, switching topology with time-varying delays, |u_k| <= 1 N m.

satellite_defaults:
  disturbance_scale: 1          # Scenario 2 of the paper ("disturbances x 2") sets this to 2

# The example: nominal inertias J0_i (kg m^2), ΔJ_i = scale × J0_i, disturbances
# d_i (N m, constant, body frame), initial states ω(0) (rad/s) and σ(0) (MRP N->B).
satellites:
  - name: sat1
    J0: [[10, 0, 4], [0, 15, 0], [4, 0, 20]]
    dJ: {scale: 0.3}             # ΔJ1 = 0.3 J01
    sigma0: [0.2, 0.2, -0.2]
    omega0: [0.45, -0.43, 0.77]
    disturbance: [0.12, -0.16, 0.12]
  - name: sat2
    J0: [[12, 1, 0.5], [1, 14, 3], [0.5, 3, 22]]
    dJ: {scale: 0.4}             # ΔJ2 = 0.4 J02
    sigma0: [0.3, 0.2, 0.3]
    omega0: [0.52, -0.26, 0.33]
    disturbance: [0.14, -0.12, 0.17]
  - name: sat3
    J0: [[15, 0.8, 2], [0.8, 19, 1], [2, 1, 21]]
    dJ: {scale: 0.25}            # ΔJ3 = 0.25 J03
    sigma0: [-0.2, 0.1, -0.1]
    omega0: [-0.26, 0.22, -0.13]
    disturbance: [0.11, -0.08, 0.12]
  - name: sat4
    J0: [[13, 0.4, 0], [0.4, 14, 0.8], [0, 0.8, 18]]
    dJ: {scale: 0.35}            # ΔJ4 = 0.35 J04
    sigma0: [0.4, -0.2, 0.1]
    omega0: [-0.37, -0.19, -0.23]
    disturbance: [0.09, -0.15, 0.1]

# The example's control parameters; readings: docs/model.md "Sliding manifolds", "Switching gain d0".
controller:
  manifold: fsm                # the paper's fast sliding manifold s = σ̇e + a σe + b sig(σe)^α
  a: 0.6
  b: 0.8
  alpha: 5/7
  eps: 1.0e-4                  # radius of the C1 patch of sig(x)^α (a reading, docs/model.md)
  d0: auto                     # docs/model.md default; gives d0 ≈ [0.02867, 0.02623, 0.01371, 0.01843]
  u_max: 1.0                   # |u_k| <= 1 N m
  boundary_layer: 0            # exact sgn (the paper's law)

# The example's desired motion (docs/model.md "Reference motion"): σd(0) = [−0.5, −0.4, 0.3] and
# ωd(t) = [0.1 cos(t/40), −0.1 sin(t/50), −0.1 cos(t/60)] rad/s, written as
# ωd,k = amplitude_k cos(t/period_k + phase_k):  −0.1 sin(x) = 0.1 cos(x + π/2).
reference:
  sigma0: [-0.5, -0.4, 0.3]
  omega:
    amplitude: [0.1, 0.1, -0.1]
    period: [40, 50, 60]
    phase: [0, pi/2, 0]

# The example's delays and switching topology (docs/model.md "Network"). A link
# `from: satj, to: sati` carries s_j to satellite i; its delay is the paper's T_ij and its k_j is k^j_ij.
#   T12 = T21 + 0.2 = T13 + 0.1 = T31 − 0.4 = T14 − 0.1 = T41 − 0.2 = T23 + 0.3
#       = T32 + 0.6 = T24 + 0.5 = T42 + 0.4 = T34 − 0.3 = T43 + 0.7
#   k^2_12(t) = k^3_13(t+1) = k^4_14(t+1.3) = k^1_21(t+2.2) = k^3_23(t+0.3)
#       = k^4_24(t+0.6) = k^1_31(t+2) = k^2_32(t+0.4) = k^4_34(t+2.6)
#       = k^1_41(t+3) = k^2_42(t+1.7) = k^3_43(t+0.8)
# so e.g. k^3_13(t) = k^2_12(t − 1). k^i_ij = 6 on every link; k^j_ij = 100 k^s_ij.
# T24, T32, T42 and T43 go negative for part of the run (T12 reaches 0.3 s, e.g. at
# t = 25π ≈ 78.5 s): the network clamps them at 0 (a reading, docs/model.md "Network"),
# and the loader warns about it.
network:
  definitions:
    T12: 0.8 + 0.5*sin(t/10)*cos(t/5)      # T12(t), in [0.3, 1.3] s
    k212: 4*(mod(t, 7) <= 6)               # k^2_12(t) = 4 if mod(t, 7) <= 6 else 0
  link_defaults:
    k_i: 6                                 # k^i_ij
    k_s: k_j/100                           # k^s_ij = k^j_ij / 100
  links:
    #  j -> i                    T_ij              k^j_ij
    - {from: sat2, to: sat1, delay: T12,       k_j: k212}             # T12,       k^2_12(t)
    - {from: sat3, to: sat1, delay: T12 - 0.1, k_j: k212(t - 1)}      # T13,       k^3_13(t)
    - {from: sat4, to: sat1, delay: T12 + 0.1, k_j: k212(t - 1.3)}    # T14,       k^4_14(t)
    - {from: sat1, to: sat2, delay: T12 - 0.2, k_j: k212(t - 2.2)}    # T21,       k^1_21(t)
    - {from: sat3, to: sat2, delay: T12 - 0.3, k_j: k212(t - 0.3)}    # T23,       k^3_23(t)
    - {from: sat4, to: sat2, delay: T12 - 0.5, k_j: k212(t - 0.6)}    # T24,       k^4_24(t)
    - {from: sat1, to: sat3, delay: T12 + 0.4, k_j: k212(t - 2)}      # T31,       k^1_31(t)
    - {from: sat2, to: sat3, delay: T12 - 0.6, k_j: k212(t - 0.4)}    # T32,       k^2_32(t)
    - {from: sat4, to: sat3, delay: T12 + 0.3, k_j: k212(t - 2.6)}    # T34,       k^4_34(t)
    - {from: sat1, to: sat4, delay: T12 + 0.2, k_j: k212(t - 3)}      # T41,       k^1_41(t)
    - {from: sat2, to: sat4, delay: T12 - 0.4, k_j: k212(t - 1.7)}    # T42,       k^2_42(t)
    - {from: sat3, to: sat4, delay: T12 - 0.7, k_j: k212(t - 0.8)}    # T43,       k^3_43(t)

# The paper states no control period, integrator or tolerance (docs/model.md "Readings"):
# these are this reproduction's choices.
simulation:
  t_end: 100                   # s, the paper's 0–100 s
  h: 0.01                      # s, control period = communication step
  substeps: 1                  # RK4 substeps per h inside the dynamics FMU
  log_every: 10                # write the MCAP every 10 steps (0.1 s)
  seed: 0
  tolerances_deg: [1, 0.1, 0.01]

output:
  path: null                   # out/paper.mcap
