# Figure 13: learning from scratch on forward walking, Ant and OP3: the four
# variants, actor and amortised-policy (proposal) performance. App. F.
entry: fig13
title: From scratch, forward walking - the four variants
kind: learning
description: >-
  As Fig. 2 for forward walking on the Ant and the OP3; solid the actor,
  dashed the amortised policy alone.
needs: [learning]
columns:
  - {id: ant_walk_forward, label: Ant fwd, body: ant, task: walk_forward}
  - {id: op3_walk_forward, label: OP3 fwd, body: op3, task: walk_forward}
learning:
  x: env_steps
  metrics: [actor_return, proposal_return]
  seeds: 4
  settings: {planner: smc, samples: 250, horizon: 10, temperature: 0.1, value_bootstrap: true}
  # The paper's settings where 2 cores allow; layer sizes are not in the
  # paper (the `paper` budget uses acme's MPO defaults, the learner's own).
  budgets:
    small:
      description: >-
        CI-sized: Ant forward walking, MPO and MPO+BC (β = 0.1), 2 seeds, 30k env steps of
        250-step episodes, small networks and batch. Early learning only;
        the MPC series run in `small_all`.
      seeds: 2
      env_steps: 30000
      episode_length: 250
      eval_every: 5000
      eval_episodes: 2
      checkpoint_every: 10000
      columns: [ant_walk_forward]
      series: [mpo, mpo_bc]
      bc_weight: [0.1]
      learner:
        policy_hidden: [128, 128]
        critic_hidden: [128, 128]
        proposal_hidden: [128, 128]
        batch: 32
        action_samples: 10
        replay_capacity: 100000
    small_all:
      description: >-
        All four variants on Ant forward walking at 2 cores' scale: 2 seeds,
        20k env steps of 250-step episodes, β = 0.1, SMC S = 250, H = 10,
        τ = 0.1 with value bootstrapping (the paper's walking settings), the
        model learned from scratch alongside; about an hour.
      seeds: 2
      env_steps: 20000
      episode_length: 250
      eval_every: 5000
      eval_episodes: 2
      checkpoint_every: 10000
      columns: [ant_walk_forward]
      bc_weight: [0.1]
      learned_model: {hidden: [128, 128], kinematics_hidden: [128, 128]}
      learner:
        policy_hidden: [128, 128]
        critic_hidden: [128, 128]
        proposal_hidden: [128, 128]
        batch: 32
        action_samples: 10
        replay_capacity: 100000
    small_short:
      description: >-
        Both columns and all four variants at a few minutes a curve: 2 seeds
        of 5k env steps of 250-step episodes, beta = 0.1, SMC with S = 100,
        H = 10 (tau and value bootstrapping at the paper's per-task values),
        the model learned from scratch alongside. Decides C6's forward-walking parts on the
        first 5k steps only (indicative: meaningful at `paper`).
      seeds: 2
      env_steps: 5000
      episode_length: 250
      eval_every: 2500
      eval_episodes: 2
      checkpoint_every: 5000
      bc_weight: [0.1]
      planner: {samples: 100, horizon: 10}
      learned_model: {hidden: [128, 128], kinematics_hidden: [128, 128]}
      learner:
        policy_hidden: [128, 128]
        critic_hidden: [128, 128]
        proposal_hidden: [128, 128]
        batch: 32
        action_samples: 10
        replay_capacity: 100000
    paper:
      description: The paper's settings (4 seeds, 1000-step episodes, acme-sized networks, batch 256); cost estimated by `mbrl run --dry-run` from this machine's one-thread `make bench` rates of 2026-12-18 (CPU only) as 2,224 days on 2 cores and 278 days on a 16-core node.
      seeds: 4
      env_steps: 20000000
      episode_length: 1000
      eval_every: 100000
      eval_episodes: 4
      checkpoint_every: 100000
      checkpoint_replay: false
  series:
    - {id: mpo, label: MPO, settings: {p_plan: 0, beta: 0}}
    - {id: mpc_mpo, label: MPC+MPO, settings: {p_plan: 0.5, beta: 0}}
    - {id: mpo_bc, label: MPO+BC, settings: {p_plan: 0, beta: [0.001, 0.01, 0.1, 1.0]}}
    - {id: mpc_mpo_bc, label: MPC+MPO+BC, settings: {p_plan: 0.5, beta: [0.001, 0.01, 0.1, 1.0]}}
claims:
  # About learning to near-optimal walking: meaningful at `paper`.
  - id: C6-early-ant-forward
    text: On Ant forward walking MPC+MPO beats MPO early in actor performance (the paper's "similar trends" to backward walking, where it does). It fails if MPC+MPO is not 2 standard errors ahead over the first 2e7 steps.
    kind: beats
    rows: [mpc_mpo]
    baseline: mpo
    columns: [ant_walk_forward]
    metric: actor_return
    env_steps: [0, 2.0e7]
    min_gap_per_step: 0.0
    min_z: 2.0
    budgets: [paper]
  - id: C6-forward-walking
    text: On forward walking the planner adds little over well-tuned MPO. It fails if the ratio leaves 0.8-1.25; a planner that does nothing is similar too, so its control C6-early-ant-forward (the same runs telling the planner apart early) must pass.
    control: C6-early-ant-forward
    kind: ratio
    rows: [mpc_mpo_bc]
    baseline: mpo
    columns: [ant_walk_forward, op3_walk_forward]
    metric: actor_return
    min_ratio: 0.8
    max_ratio: 1.25
    budgets: [paper]
