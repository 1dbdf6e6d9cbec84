# Paper, Scenario 2b, k^i_ij = 3 and k^j_ij = 2 (Figs. 9-10, legend K^i = 3). Same switching
# pattern and delays as paper.yaml; only the weights change. paper.yaml writes the pattern
# as the definition k212 with amplitude 4; a definition can be overridden through `extends`,
# so only k212 is restated here (amplitude 2) and every link picks it up.
extends: paper.yaml
name: paper-k3-2
description: Scenario 2, weights k^i = 3, k^j = 2 (Figs. 9-10).
network:
  definitions:
    k212: 2*(mod(t, 7) <= 6)     # k^2_12(t) with amplitude k^j = 2 (paper.yaml: 4)
  link_defaults:
    k_i: 3
