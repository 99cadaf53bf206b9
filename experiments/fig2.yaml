# Figure 2: learning from scratch on go-to-target-pose (Ant, OP3) and backward
# walking: MPO, MPC+MPO, MPO+BC and MPC+MPO+BC; reward and targets reached
# against environment steps, for the actor (with planning) and the proposal
# alone (its mean action). Sec. 5.2; settings App. E.
entry: fig2
title: From scratch - MPO vs MPC+MPO vs MPO+BC vs MPC+MPO+BC
kind: learning
description: >-
  Left and centre: GTTP on the Ant and the OP3 (reward and targets reached);
  right: backward walking. Solid: actor performance (p_plan of actions from
  the planner); dashed: the proposal's mean action without planning.
needs: [learning]
columns:
  - {id: ant_gttp, label: Ant GTTP, body: ant, task: gttp}
  - {id: op3_gttp, label: OP3 GTTP, body: op3, task: gttp}
  - {id: ant_walk_backward, label: Ant bwd, body: ant, task: walk_backward}
  - {id: op3_walk_backward, label: OP3 bwd, body: op3, task: walk_backward}
learning:
  x: env_steps
  metrics: [actor_return, proposal_return, targets_reached]
  seeds: 4
  settings:
    planner: smc
    samples: 250
    horizon: 10
    temperature: [0.001, 0.01, 0.1]   # 0.01 best except Ant walking (0.1)
    actors: 64
    batch: 256
    trajectory_length: 10
    replay_trajectories: 1000000
    rate_limit_actor_steps_per_learner_step: {walking: 8, gttp: 16}
    mpo_epsilon: [0.1, 0.5]
    mpo_epsilon_mean: [0.0005, 0.0001, 0.005, 0.01]
    mpo_epsilon_cov: 0.00001
    critic: {bins: 101, range: [0, 300], retrace: true}
    target_update_period: 200
    adam_lr: {policy: 0.0003, critic: 0.0003, duals: 0.0001, model: 0.0001}
    value_bootstrap: {walking: true, gttp: false}
  # The paper's settings where 2 cores allow; layer sizes are not in the
  # paper (the `paper` budget uses acme's MPO defaults, the learner's own).
  budgets:
    small:
      description: >-
        CI-sized, for C6's early half: Ant GTTP, MPO against MPC+MPO (SMC with
        the paper's S = 250, H = 10, τ = 0.01, through a model learned from
        scratch alongside, batch 256), 3 seeds, 10k env steps of 250-step
        episodes, 128-wide networks, the MPO learner's batch 32. Early
        learning only: about 15 minutes on 2 cores (an MPC+MPO job plans
        about 4,500 actions at some 10 a second beside the learner).
      seeds: 3
      env_steps: 10000
      episode_length: 250
      eval_every: 5000
      eval_episodes: 2
      checkpoint_every: 10000
      columns: [ant_gttp]
      series: [mpo, mpc_mpo]
      planner: {samples: 250, horizon: 10}
      learned_model: {hidden: [128, 128], kinematics_hidden: [128, 128]}
      learner:
        policy_hidden: [128, 128]
        critic_hidden: [128, 128]
        proposal_hidden: [128, 128]
        batch: 32
        action_samples: 10
        replay_capacity: 100000
    small_actors:
      description: >-
        The small budget's MPO series with 2 lockstep actors beside the
        learner (`actors: 2`): the same seeds, env steps and settings, for
        what parallel actors do to a run's speed and its curve; the same
        numbers on any thread count. About a minute on 2 cores.
      seeds: 3
      env_steps: 10000
      episode_length: 250
      eval_every: 5000
      eval_episodes: 2
      checkpoint_every: 10000
      actors: 2
      columns: [ant_gttp]
      series: [mpo]
      learner:
        policy_hidden: [128, 128]
        critic_hidden: [128, 128]
        proposal_hidden: [128, 128]
        batch: 32
        action_samples: 10
        replay_capacity: 100000
    small_walking:
      description: >-
        Part 1's CI budget: Ant backward walking, MPO and MPO+BC (β = 0.1), 2
        seeds, 30k env steps of 250-step episodes, small networks and batch.
      seeds: 2
      env_steps: 30000
      episode_length: 250
      eval_every: 5000
      eval_episodes: 2
      checkpoint_every: 10000
      columns: [ant_walk_backward]
      series: [mpo, mpo_bc]
      bc_weight: [0.1]
      learner:
        policy_hidden: [128, 128]
        critic_hidden: [128, 128]
        proposal_hidden: [128, 128]
        batch: 32
        action_samples: 10
        replay_capacity: 100000
    gpu_check:
      description: >-
        scripts/gpu-check.sh's run: `small_walking`'s MPO series for 20k env
        steps over 3 seeds, once with `--device cuda` and once on the CPU, so
        the two devices' returns can be compared (not bit-identical: the GPU
        sums in another order). About a minute on a 16-core node.
      seeds: 3
      env_steps: 20000
      episode_length: 250
      eval_every: 5000
      eval_episodes: 2
      checkpoint_every: 10000
      columns: [ant_walk_backward]
      series: [mpo]
      learner:
        policy_hidden: [128, 128]
        critic_hidden: [128, 128]
        proposal_hidden: [128, 128]
        batch: 32
        action_samples: 10
        replay_capacity: 100000
    small_walking_dual_lr:
      description: >-
        `small_walking` with the duals' learning rate at 1e-2 (acme's
        default) instead of the paper's 1e-4: whether the KL constraints
        bind at small budgets (`kl_q_rel`, η, α_μ, α_Σ in the curves).
      seeds: 2
      env_steps: 30000
      episode_length: 250
      eval_every: 5000
      eval_episodes: 2
      checkpoint_every: 10000
      columns: [ant_walk_backward]
      series: [mpo, mpo_bc]
      bc_weight: [0.1]
      learner:
        policy_hidden: [128, 128]
        critic_hidden: [128, 128]
        proposal_hidden: [128, 128]
        batch: 32
        action_samples: 10
        replay_capacity: 100000
        dual_lr: 0.01
    small_walking_batch128:
      description: >-
        `small_walking` at the learner's batch 128 instead of 32 (four times
        the sample reuse per learner step).
      seeds: 2
      env_steps: 30000
      episode_length: 250
      eval_every: 5000
      eval_episodes: 2
      checkpoint_every: 10000
      columns: [ant_walk_backward]
      series: [mpo, mpo_bc]
      bc_weight: [0.1]
      learner:
        policy_hidden: [128, 128]
        critic_hidden: [128, 128]
        proposal_hidden: [128, 128]
        batch: 128
        action_samples: 10
        replay_capacity: 100000
    small_all:
      description: >-
        All four variants on Ant GTTP and Ant backward walking at 2 cores'
        scale: 2 seeds, 20k env steps of 250-step episodes, β = 0.1, SMC
        S = 250, H = 10 (τ and value bootstrapping at the paper's per-task
        values), the model learned from scratch alongside; about an hour.
      seeds: 2
      env_steps: 20000
      episode_length: 250
      eval_every: 5000
      eval_episodes: 2
      checkpoint_every: 10000
      columns: [ant_gttp, ant_walk_backward]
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
        Every column and all four variants at a few minutes a curve: 2 seeds
        of 5k env steps of 250-step episodes, beta = 0.1, SMC with S = 100,
        H = 10 (tau and value bootstrapping at the paper's per-task values),
        the model learned from scratch alongside. Decides C6's parts on the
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
      description: The paper's settings (4 seeds, 1000-step episodes, acme-sized networks, batch 256); cost estimated by `mbrl run --dry-run` from this machine's one-thread `make bench` rates of 2026-12-18 (CPU only) as 3,524 days on 2 cores and 441 days on a 16-core node.
      seeds: 4
      env_steps: 20000000
      episode_length: 1000
      eval_every: 100000
      eval_episodes: 4
      checkpoint_every: 100000
      checkpoint_replay: false
  series:
    - {id: mpo, label: MPO, settings: {alpha: 1, beta: 0, p_plan: 0}}
    - {id: mpc_mpo, label: MPC+MPO, settings: {alpha: 1, beta: 0, p_plan: 0.5}}
    - {id: mpo_bc, label: MPO+BC, settings: {alpha: 1, beta: [0.001, 0.01, 0.1, 1.0], p_plan: 0}}
    - {id: mpc_mpo_bc, label: MPC+MPO+BC, settings: {alpha: 1, beta: [0.001, 0.01, 0.1, 1.0], p_plan: 0.5}}
claims:
  # C6's other parts are about the proposal and the end of learning, which
  # 20k env steps do not reach: meaningful at `paper`.
  # C6's first half is about early learning: checked at `small` (Ant GTTP,
  # the column that budget runs); the OP3 column at `paper`.
  - id: C6-early-ant
    text: From scratch, MPC+MPO beats MPO early in actor performance on Ant GTTP. It fails if MPC+MPO is not 2 standard errors ahead over the first 2e7 steps (at `small`, its whole run).
    kind: beats
    rows: [mpc_mpo]
    baseline: mpo
    columns: [ant_gttp]
    metric: actor_return
    env_steps: [0, 2.0e7]
    min_gap_per_step: 0.0
    min_z: 2.0
    known_failure:
      small: "on the portable matrix-product path (`--gemm portable`: the same numbers on any x86-64 CPU with AVX2 and FMA), MPC+MPO's actor is ahead of MPO's by 9.7, 8.3 and -1.0 per 250-step episode (seeds 0-2; mean 5.7 = 0.023 per step), 1.7 s.e. of the per-seed gaps, short of 2: 3 seeds of 10k steps, where the model's loss is still 0.27-0.34, do not resolve a gain this small (the paper's window is 2e7 steps). Before the path was pinned, the same seeds gave 1.6 s.e. on one CPU and passed on two others"
  - id: C6-early-op3
    text: From scratch, MPC+MPO beats MPO early in actor performance on OP3 GTTP. It fails if MPC+MPO is not 2 standard errors ahead over the first 2e7 steps.
    kind: beats
    rows: [mpc_mpo]
    baseline: mpo
    columns: [op3_gttp]
    metric: actor_return
    env_steps: [0, 2.0e7]
    min_gap_per_step: 0.0
    min_z: 2.0
    budgets: [paper]
  - id: C6-proposal
    text: >-
      Without BC the proposal of MPC+MPO is only as good as MPO's; adding BC
      fixes that: MPC+MPO+BC's proposal beats MPC+MPO's. It fails if the BC
      proposal is not 2 standard errors ahead.
    kind: beats
    rows: [mpc_mpo_bc]
    baseline: mpc_mpo
    columns: [ant_gttp, op3_gttp]
    metric: proposal_return
    min_gap_per_step: 0.0
    min_z: 2.0
    budgets: [paper]
  - id: C6-best
    text: MPC+MPO+BC is best in actor and proposal performance on GTTP. It fails if any other variant comes within 2 standard errors.
    kind: beats
    rows: [mpc_mpo_bc]
    baseline: mpo
    columns: [ant_gttp, op3_gttp]
    metric: actor_return
    min_gap_per_step: 0.0
    min_z: 2.0
    budgets: [paper]
  - id: C6-walking
    text: On walking, the gains are small; well-tuned MPO is a strong baseline. It fails if the ratio leaves 0.8-1.25; broken agents are similar too, so its control C6-best must pass.
    kind: ratio
    rows: [mpc_mpo_bc]
    baseline: mpo
    columns: [ant_walk_backward, op3_walk_backward]
    metric: actor_return
    min_ratio: 0.8
    max_ratio: 1.25
    control: C6-best
    budgets: [paper]
