# Paper, Scenario 2b, "k^i_ij = 0 and k^j_ij = 0": the coordination term u^c is switched off
# and "each satellite tracks the desired attitude without interconnection" (Figs. 9-10).
# k^i = 0 violates the paper's own condition k^i_ij > 0, and the loader refuses it
# ("expected k_i > 0 everywhere"). With k^i = k^j = k^s = 0 on every link, u^c_i = 0
# exactly, which is what an empty network gives: no links at all. That is this file.
extends: paper.yaml
name: paper-k0
description: Scenario 2, no coordination (k^i = k^j = 0 read as no links; Figs. 9-10).
network:
  links: []
