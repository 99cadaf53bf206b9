# Figure 14: named in the paper's list of figures; the extracted text ends
# inside App. F.3, before it is described. Kept so that `list` and `make
# fig14` say what it needs.
entry: fig14
title: "Transfer details (not described in the text)"
kind: described
description: >-
  The paper names this figure but its text, as available, ends before
  describing it: no settings, series or numbers to reproduce yet.
needs: [transfer, paper_text]
