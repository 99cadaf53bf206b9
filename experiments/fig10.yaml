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
  budgets:
    small:
      description: >-
        2 cores' scale: OP3 GTTP, MPC+MPO+BC (β = 0.1), 2 seeds, 5k env
        steps of 250-step episodes, H = 10, τ = 0.01, the model learned from
        scratch alongside; S = 1000 plans at about 4 actions/s, so about 20
        minutes in all. Early learning only.
      seeds: 2
      env_steps: 5000
      episode_length: 250
      eval_every: 2500
      eval_episodes: 2
      checkpoint_every: 5000
      bc_weight: [0.1]
      planner: {horizon: 10, temperature: 0.01}
      learned_model: {hidden: [128, 128], kinematics_hidden: [128, 128]}
      learner:
        policy_hidden: [128, 128]
        critic_hidden: [128, 128]
        proposal_hidden: [128, 128]
        batch: 32
        action_samples: 10
        replay_capacity: 100000
    paper:
      description: The paper's settings (2 seeds for ablations, 1000-step episodes, acme-sized networks, batch 256, the model 256-256); cost estimated by `mbrl run --dry-run` from this machine's one-thread `make bench` rates of 2026-12-18 (CPU only) as 206 days on 2 cores and 78 days on a 16-core node.
      seeds: 2
      env_steps: 20000000
      episode_length: 1000
      eval_every: 100000
      eval_episodes: 4
      checkpoint_every: 100000
      checkpoint_replay: false
  series:
    - {id: s50_p05, label: "S = 50, p_plan 0.5", settings: {samples: 50, p_plan: 0.5, beta: 0.1}}
    - {id: s250_p05, label: "S = 250, p_plan 0.5", settings: {samples: 250, p_plan: 0.5, beta: 0.1}}
    - {id: s1000_p05, label: "S = 1000, p_plan 0.5", settings: {samples: 1000, p_plan: 0.5, beta: 0.1}}
    - {id: s250_p1, label: "S = 250, p_plan 1.0", settings: {samples: 250, p_plan: 1.0, beta: 0.1}}
claims:
  # Ablations of whole learning curves (2e7 env steps in the paper): at
  # `small` (10k steps) every curve is still near its start, so the claims
  # are meaningful at `paper`; `small` shows the curves.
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
    budgets: [paper]
  - id: C7-p-plan
    text: p_plan = 0.5 slightly beats p_plan = 1.0. It fails if p_plan = 0.5 is not 1 standard error ahead.
    kind: beats
    rows: [s250_p05]
    baseline: s250_p1
    columns: [op3_gttp]
    metric: actor_return
    min_gap_per_step: 0.0
    min_z: 1.0
    budgets: [paper]
