# paper.yaml without the torque limit (|u_k| <= 1 N m removed): the law as analysed, with
# nothing clipping it. See docs/reproduction.md for why this case is shown next to the
# literal one.
extends: paper.yaml
name: paper-nolimit
description: paper.yaml without the torque limit (controller.u_max = null).
controller:
  u_max: null
