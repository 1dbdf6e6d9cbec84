# Paper, Scenario 1 at a control period h = 1 ms instead of paper.yaml's 10 ms. The paper
# states no step size; its figures floor at ~1e-5 deg (docs/reproduction.md, "Step size: the floor").
# log_every 100 keeps the log at 10 Hz (every 0.1 s), like paper.yaml's 10 x 10 ms.
extends: paper.yaml
name: paper-h1ms
description: Scenario 1 at h = 1 ms.
simulation:
  h: 0.001
  log_every: 100
