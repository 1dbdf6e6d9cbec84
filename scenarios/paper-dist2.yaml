# Paper, Scenario 1 with the disturbance torques doubled (Figs. 5-6: "by increasing the
# disturbance torque to twice"). Everything else is paper.yaml. Note: d0 = auto is computed
# from the doubled disturbance, so the switching gain grows with it (docs/model.md, "Switching gain d0").
extends: paper.yaml
name: paper-dist2
description: Scenario 1 with disturbances x 2 (Figs. 5-6).
satellite_defaults:
  disturbance_scale: 2
