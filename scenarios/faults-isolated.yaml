# faults-actuator.yaml plus isolation: sat3 stops transmitting when its actuators fail, and
# its neighbours see nothing from it (hold: zero). The three healthy satellites keep
# coordinating among themselves and track the reference; the relative attitude to sat3 is
# lost. Format: docs/scenario-format.md, "Faults".
extends: faults-actuator.yaml
name: faults-isolated
description: sat3's actuators fail at t = 20 s and it goes silent (neighbours see zero).
faults:
  silent:
    - {satellite: sat3, start: 20, hold: zero}
