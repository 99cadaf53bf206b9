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
  budgets:
    small:
      description: >-
        2 cores' scale: MPC+MPO+BC (β = 0.1) with and without value
        bootstrapping on OP3 GTTP, OP3 and Ant forward walking, 2 seeds, 5k
        env steps of 250-step episodes, S = 250, H = 10, τ at the paper's
        per-task values, the model learned from scratch alongside; about 20
        minutes. Early learning only.
      seeds: 2
      env_steps: 5000
      episode_length: 250
      eval_every: 2500
      eval_episodes: 2
      checkpoint_every: 5000
      bc_weight: [0.1]
      planner: {samples: 250, horizon: 10}
      learned_model: {hidden: [128, 128], kinematics_hidden: [128, 128]}
      learner:
        policy_hidden: [128, 128]
        critic_hidden: [128, 128]
        proposal_hidden: [128, 128]
        batch: 32
        action_samples: 10
        replay_capacity: 100000
    paper:
      description: The paper's settings (2 seeds for ablations, 1000-step episodes, acme-sized networks, batch 256, the model 256-256); cost estimated by `mbrl run --dry-run` from this machine's one-thread `make bench` rates of 2026-12-18 (CPU only) as 339 days on 2 cores and 64 days on a 16-core node.
      seeds: 2
      env_steps: 20000000
      episode_length: 1000
      eval_every: 100000
      eval_episodes: 4
      checkpoint_every: 100000
      checkpoint_replay: false
  series:
    - {id: with_value, label: with V, settings: {value_bootstrap: true, p_plan: 0.5, beta: 0.1}}
    - {id: without_value, label: without V, settings: {value_bootstrap: false, p_plan: 0.5, beta: 0.1}}
claims:
  # Ablations of whole learning curves: meaningful at `paper` (see fig10.yaml).
  - id: C7-value-walking
    text: Value bootstrapping in the planner helps walking. It fails if bootstrapping is not 2 standard errors ahead.
    kind: beats
    rows: [with_value]
    baseline: without_value
    columns: [op3_walk_forward, ant_walk_forward]
    metric: actor_return
    min_gap_per_step: 0.0
    min_z: 2.0
    budgets: [paper]
  - id: C7-value-gttp
    text: Value bootstrapping in the planner hurts OP3 GTTP. It fails if planning without it is not 2 standard errors ahead.
    kind: beats
    rows: [without_value]
    baseline: with_value
    columns: [op3_gttp]
    metric: actor_return
    min_gap_per_step: 0.0
    min_z: 2.0
    budgets: [paper]
