# Monte Carlo over Scenario 1 of Liang, Sun, Wang (2013) without the torque limit
# (paper.yaml with controller.u_max = null, like paper-nolimit.yaml): 64 runs, each with
#   - the inertia uncertainty dJ_i dispersed +-30 %: dJ_i <- f_i dJ_i, f_i ~ U(0.7, 1.3)
#     (J = J0 + f dJ stays symmetric, positive definite and physical; draws that are not
#     are redrawn);
#   - the disturbances dispersed +-50 %, every axis on its own: d_i,k <- f_i,k d_i,k, f ~ U(0.5, 1.5);
#   - uniformly random initial attitudes sigma_i(0) (Haar measure on SO(3), short MRP).
# The controller keeps the nominal d0 (redesign_d0: false): it is designed once for the
# nominal dJ and d, and the dispersions test its robustness.
# Run:  swarm-run scenarios/montecarlo.yaml --workers 2   (out/montecarlo/: run-<k>.mcap,
# summary.csv, summary.parquet, settling-times.png). Re-make run 17 alone:
#       swarm-run scenarios/montecarlo.yaml --set sweep.only=17
# Format: docs/scenario-format.md, "Sweeps".
extends: paper.yaml
name: montecarlo
description: >-
  Scenario 1 without the torque limit, 64 Monte Carlo runs: dJ +-30 %, disturbances +-50 %,
  random initial attitudes; the distribution of the settling times.

controller:
  u_max: null

sweep:
  runs: 64
  seed: 2013
  redesign_d0: false
  disperse:
    - inertia: {dJ_scale: [0.7, 1.3]}
    - disturbance: {scale: [0.5, 1.5], per: component}
    - attitude: uniform
