# Figure 16: named in the paper's list of figures as a transfer detail
# ("For more transfer results and plots showing amortized policy performance
# see the supplement (Sec. F.3)"); the extracted text ends before describing
# it. OUR READING: the amortised-policy panels of Fig. 3's GTTP -> backward walking runs (the
# policy's mean action alone, without planning). Its jobs and results are
# Fig. 3's (`panels_of`): `make fig16` runs what Fig. 3's budget has not run
# yet, and draws.
entry: fig16
title: "Transfer, GTTP -> backward walking: the amortised policy (our reading of a figure the text only names)"
kind: learning
description: >-
  Our reading: Fig. 3's GTTP -> backward walking transfer runs, the amortised policy's mean
  action without planning, for every series Fig. 3's budget runs.
panels_of: {entry: fig3, columns: [ant_gttp_to_bwd, op3_gttp_to_bwd], metrics: [proposal_return]}
