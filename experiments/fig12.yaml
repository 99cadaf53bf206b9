# Figure 12: value bootstrapping in the planner (V(s) = mean Q over 10 policy
# actions), on GTTP and walking.
entry: fig12
title: Ablation - value bootstrapping in the planner
kind: learning
description: Bootstrapping helps walking and hurts OP3 GTTP.
needs: [learning, learned_model, planning_actor, value_bootstrap]
columns:
  - {id: op3_gttp, label: OP3 GTTP, body: op3, task: gttp}
  - {id: op3_walk_forward, label: OP3 fwd, body: op3, task: walk_forward}
  - {id: ant_walk_forward, label: Ant fwd, body: ant, task: walk_forward}
learning:
  x: env_steps
  metrics: [actor_return]
  seeds: 2
  settings: {samples: 250, horizon: 10, p_plan: 0.5, value_actions: 10}
  series:
    - {id: with_value, label: with V, settings: {value_bootstrap: true}}
    - {id: without_value, label: without V, settings: {value_bootstrap: false}}
claims:
  - id: C7-value-walking
    text: Value bootstrapping in the planner helps walking. It fails if bootstrapping is not 2 standard errors ahead.
    kind: beats
    rows: [with_value]
    baseline: without_value
    columns: [op3_walk_forward, ant_walk_forward]
    metric: actor_return
    min_gap_per_step: 0.0
    min_z: 2.0
  - id: C7-value-gttp
    text: Value bootstrapping in the planner hurts OP3 GTTP. It fails if planning without it is not 2 standard errors ahead.
    kind: beats
    rows: [without_value]
    baseline: with_value
    columns: [op3_gttp]
    metric: actor_return
    min_gap_per_step: 0.0
    min_z: 2.0
