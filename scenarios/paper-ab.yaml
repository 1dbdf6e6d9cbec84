# Paper, Scenario 2a: a = 0.6, b = 0.8 raised to a = 1.2, b = 1.6, all else as Scenario 1
# (Figs. 7-8: "settling time is increased from 38 to 50 s").
extends: paper.yaml
name: paper-ab
description: Scenario 2, larger manifold gains a = 1.2, b = 1.6 (Figs. 7-8).
controller:
  a: 1.2
  b: 1.6
