# Paper, Scenario 2b, k^i_ij = 6 and k^j_ij = 4: the "decreased from 6 to 3 and 4 to 2"
# reading of the K^i = 6 curve of Figs. 9-10, which is Scenario 1 itself. This file only
# renames it so the curve is labelled; its run must equal paper.yaml's bit for bit.
extends: paper.yaml
name: paper-k6-4
description: Scenario 2, weights k^i = 6, k^j = 4 (= Scenario 1; Figs. 9-10, the text's reading).
