# paper.yaml without the torque limit, over a bad network: jittery delays, lossy links,
# a drop-out window and a satellite that goes silent. Reproducible: the random draws come
# from simulation.seed. Format: docs/scenario-format.md, "Faults".
extends: paper.yaml
name: faults-network
description: paper.yaml without the torque limit; jitter, packet loss, a drop-out and a silent sender.
controller:
  u_max: null
faults:
  jitter:
    - {amplitude: 0.05}                          # s, on every link
  packet_loss:
    - {probability: 0.05}                        # every link
    - {from: sat2, to: sat1, probability: 0.3}   # a worse one
  dropouts:
    - {from: sat2, to: sat1, start: 20, end: 30}
    - {to: sat3, start: 60, end: 65}             # everything into sat3
  silent:
    - {satellite: sat4, start: 80, hold: last}   # its neighbours keep its last value
