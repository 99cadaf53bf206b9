# Figure 18: named in the paper's list of figures; the extracted text ends
# inside App. F.3, before it is described. Kept so that `list` and `make
# fig18` say what it needs.
entry: fig18
title: "Deterministic vs PETS-style stochastic models, further tasks (not described in the text)"
kind: described
description: >-
  The paper names this figure but its text, as available, ends before
  describing it: no settings, series or numbers to reproduce yet.
needs: [stochastic_models, paper_text]
