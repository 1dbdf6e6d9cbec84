# Paper, Scenario 2b, k^i_ij = 6 and k^j_ij = 3 as the list of the three runs states
# (Figs. 9-10, legend K^i = 6). The next sentence says "decreased from 6 to 3 and 4 to 2",
# i.e. K^i = 6 is Scenario 1 (k^j = 4): that reading is paper-k6-4.yaml. We run both.
extends: paper.yaml
name: paper-k6-3
description: Scenario 2, weights k^i = 6, k^j = 3 (Figs. 9-10, the list's reading).
network:
  definitions:
    k212: 3*(mod(t, 7) <= 6)     # k^2_12(t) with amplitude k^j = 3 (paper.yaml: 4)
