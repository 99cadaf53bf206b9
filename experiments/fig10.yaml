# Figure 10: MPC+MPO+BC on OP3 GTTP, sweeping the number of samples S and
# p_plan (H = 10). App. F, ablations.
entry: fig10
title: Ablation - samples S and p_plan, MPC+MPO+BC on OP3 GTTP (H = 10)
kind: learning
description: S matters little around S = 250; p_plan = 0.5 slightly beats 1.0.
needs: [learning, learned_model, planning_actor]
columns:
  - {id: op3_gttp, label: OP3 GTTP, body: op3, task: gttp}
learning:
  x: env_steps
  metrics: [actor_return, targets_reached]
  seeds: 2
  settings: {horizon: 10, temperature: 0.01}
  series:
    - {id: s50_p05, label: "S = 50, p_plan 0.5", settings: {samples: 50, p_plan: 0.5}}
    - {id: s250_p05, label: "S = 250, p_plan 0.5", settings: {samples: 250, p_plan: 0.5}}
    - {id: s1000_p05, label: "S = 1000, p_plan 0.5", settings: {samples: 1000, p_plan: 0.5}}
    - {id: s250_p1, label: "S = 250, p_plan 1.0", settings: {samples: 250, p_plan: 1.0}}
claims:
  - id: C7-samples
    text: The number of samples matters little around S = 250. It fails if the ratio leaves 0.8-1.25; its control C7-p-plan shows the same runs telling settings apart.
    kind: ratio
    rows: [s50_p05, s1000_p05]
    baseline: s250_p05
    columns: [op3_gttp]
    metric: actor_return
    min_ratio: 0.8
    max_ratio: 1.25
    control: C7-p-plan
  - id: C7-p-plan
    text: p_plan = 0.5 slightly beats p_plan = 1.0. It fails if p_plan = 0.5 is not 1 standard error ahead.
    kind: beats
    rows: [s250_p05]
    baseline: s250_p1
    columns: [op3_gttp]
    metric: actor_return
    min_gap_per_step: 0.0
    min_z: 1.0
