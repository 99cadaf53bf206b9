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
  budgets:
    small:
      description: >-
        2 cores' scale: OP3 GTTP, MPC+MPO+BC (β = 0.1), 2 seeds, 5k env
        steps of 250-step episodes, S = 250, τ = 0.01, the model learned from
        scratch alongside; about 15 minutes. Early learning only.
      seeds: 2
      env_steps: 5000
      episode_length: 250
      eval_every: 2500
      eval_episodes: 2
      checkpoint_every: 5000
      bc_weight: [0.1]
      planner: {samples: 250, temperature: 0.01}
      learned_model: {hidden: [128, 128], kinematics_hidden: [128, 128]}
      learner:
        policy_hidden: [128, 128]
        critic_hidden: [128, 128]
        proposal_hidden: [128, 128]
        batch: 32
        action_samples: 10
        replay_capacity: 100000
    paper:
      description: The paper's settings (2 seeds for ablations, 1000-step episodes, acme-sized networks, batch 256, the model 256-256); cost estimated by `mbrl run --dry-run` from this machine's one-thread `make bench` rates of 2026-12-18 (CPU only) as 186 days on 2 cores and 54 days on a 16-core node.
      seeds: 2
      env_steps: 20000000
      episode_length: 1000
      eval_every: 100000
      eval_episodes: 4
      checkpoint_every: 100000
      checkpoint_replay: false
  series:
    - {id: h5_p05, label: "H = 5, p_plan 0.5", settings: {horizon: 5, p_plan: 0.5, beta: 0.1}}
    - {id: h10_p05, label: "H = 10, p_plan 0.5", settings: {horizon: 10, p_plan: 0.5, beta: 0.1}}
    - {id: h20_p05, label: "H = 20, p_plan 0.5", settings: {horizon: 20, p_plan: 0.5, beta: 0.1}}
    - {id: h10_p1, label: "H = 10, p_plan 1.0", settings: {horizon: 10, p_plan: 1.0, beta: 0.1}}
claims:
  # Ablations of whole learning curves: meaningful at `paper` (see fig10.yaml).
  - id: C7-horizon
    text: The horizon matters little around H = 10. It fails if the ratio leaves 0.8-1.25; its control C7-p-plan-horizon shows the same runs telling settings apart.
    control: C7-p-plan-horizon
    kind: ratio
    rows: [h5_p05, h20_p05]
    baseline: h10_p05
    columns: [op3_gttp]
    metric: actor_return
    min_ratio: 0.8
    max_ratio: 1.25
    budgets: [paper]
  - id: C7-p-plan-horizon
    text: At S = 250, H = 10, p_plan = 0.5 slightly beats p_plan = 1.0 (as in Fig. 10). It fails if p_plan = 0.5 is not 1 standard error ahead.
    kind: beats
    rows: [h10_p05]
    baseline: h10_p1
    columns: [op3_gttp]
    metric: actor_return
    min_gap_per_step: 0.0
    min_z: 1.0
    budgets: [paper]
