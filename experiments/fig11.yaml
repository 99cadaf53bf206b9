# Figure 11: MPC+MPO+BC on OP3 GTTP, sweeping the horizon H and p_plan (S = 250).
entry: fig11
title: Ablation - horizon H and p_plan, MPC+MPO+BC on OP3 GTTP (S = 250)
kind: learning
description: The horizon matters little around H = 10; p_plan 0.5 slightly beats 1.0.
needs: [learning, learned_model, planning_actor]
columns:
  - {id: op3_gttp, label: OP3 GTTP, body: op3, task: gttp}
learning:
  x: env_steps
  metrics: [actor_return, targets_reached]
  seeds: 2
  settings: {samples: 250, temperature: 0.01}
  series:
    - {id: h5_p05, label: "H = 5, p_plan 0.5", settings: {horizon: 5, p_plan: 0.5}}
    - {id: h10_p05, label: "H = 10, p_plan 0.5", settings: {horizon: 10, p_plan: 0.5}}
    - {id: h20_p05, label: "H = 20, p_plan 0.5", settings: {horizon: 20, p_plan: 0.5}}
    - {id: h10_p1, label: "H = 10, p_plan 1.0", settings: {horizon: 10, p_plan: 1.0}}
claims:
  - id: C7-horizon
    text: The horizon matters little around H = 10. It fails if the ratio leaves 0.8-1.25 (no claim of this entry can serve as its positive control yet).
    kind: ratio
    rows: [h5_p05, h20_p05]
    baseline: h10_p05
    columns: [op3_gttp]
    metric: actor_return
    min_ratio: 0.8
    max_ratio: 1.25
