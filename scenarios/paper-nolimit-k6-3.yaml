# paper-k6-3.yaml without the torque limit (|u_k| <= 1 N m removed): the law as analysed, with
# nothing clipping it. See docs/reproduction.md for why this case is shown next to the
# literal one.
extends: paper-k6-3.yaml
name: paper-nolimit-k6-3
description: paper-k6-3.yaml without the torque limit (controller.u_max = null).
controller:
  u_max: null
