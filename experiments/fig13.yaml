# Figure 13: learning from scratch on forward walking, Ant and OP3: the four
# variants, actor and amortised-policy (proposal) performance. App. F.
entry: fig13
title: From scratch, forward walking - the four variants
kind: learning
description: >-
  As Fig. 2 for forward walking on the Ant and the OP3; solid the actor,
  dashed the amortised policy alone.
needs: [learning, learned_model]
columns:
  - {id: ant_walk_forward, label: Ant fwd, body: ant, task: walk_forward}
  - {id: op3_walk_forward, label: OP3 fwd, body: op3, task: walk_forward}
learning:
  x: env_steps
  metrics: [actor_return, proposal_return]
  seeds: 4
  settings: {planner: smc, samples: 250, horizon: 10, temperature: 0.1, value_bootstrap: true}
  series:
    - {id: mpo, label: MPO, settings: {p_plan: 0, beta: 0}}
    - {id: mpc_mpo, label: MPC+MPO, settings: {p_plan: 0.5, beta: 0}}
    - {id: mpo_bc, label: MPO+BC, settings: {p_plan: 0, beta: [0.001, 0.01, 0.1, 1.0]}}
    - {id: mpc_mpo_bc, label: MPC+MPO+BC, settings: {p_plan: 0.5, beta: [0.001, 0.01, 0.1, 1.0]}}
claims:
  - id: C6-forward-walking
    text: On forward walking the planner adds little over well-tuned MPO. It fails if the ratio leaves 0.8-1.25 (no claim of this entry can serve as its positive control yet).
    kind: ratio
    rows: [mpc_mpo_bc]
    baseline: mpo
    columns: [ant_walk_forward, op3_walk_forward]
    metric: actor_return
    min_ratio: 0.8
    max_ratio: 1.25
