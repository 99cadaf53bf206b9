# Figure 16: named in the paper's list of figures; the extracted text ends
# inside App. F.3, before it is described. Kept so that `list` and `make
# fig16` say what it needs.
entry: fig16
title: "Transfer details: amortised-policy performance, further tasks (not described in the text)"
kind: described
description: >-
  The paper names this figure but its text, as available, ends before
  describing it: no settings, series or numbers to reproduce yet.
needs: [transfer, paper_text]
