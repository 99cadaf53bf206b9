# Figure 3: model and proposal transfer - GTTP -> GTTP, forward walking ->
# GTTP, GTTP -> backward walking (Ant, OP3). Sec. 5.3-5.4, App. F.3.
# Figs. 14-16 (transfer details, amortised policy; named, not described in
# the text) are, in our reading, the amortised-policy panels of these runs:
# the dashed `proposal_return` curves of figures/fig3.*.
entry: fig3
title: Transfer of the model (frozen / fine-tuned) and of the proposal
kind: learning
description: >-
  Solid lines: the actor; dashed: the amortised policy's mean action alone.
  Series: MPO+BC and MPC+MPO+BC learning from scratch on the target task,
  MPC+MPO+BC with the source's model fine-tuned (+Finetune) or frozen
  (+Frozen), and each with proposal transfer (`+ PT`: a mixture of the
  source's task-agnostic proposal and the learned policy, the reloaded weight
  annealed 1 -> 0 over M learner steps, best M shown per series). GTTP -> GTTP
  transfers the dynamics and FK models, otherwise the dynamics model only.
  The sources are `make pretrain`'s model and task-agnostic proposal of the
  source column (assets/pretrained/<body>_<source task>/), not the paper's
  best MPC+MPO+BC agent of the source task (docs/deviations.md).
needs: [learning, learned_model, planning_actor, transfer]
columns:
  - {id: ant_gttp_to_gttp, label: Ant GTTP -> GTTP, body: ant, task: gttp, source: gttp}
  - {id: ant_fwd_to_gttp, label: Ant fwd -> GTTP, body: ant, task: gttp, source: walk_forward}
  - {id: ant_gttp_to_bwd, label: Ant GTTP -> bwd, body: ant, task: walk_backward, source: gttp}
  - {id: op3_gttp_to_gttp, label: OP3 GTTP -> GTTP, body: op3, task: gttp, source: gttp}
  - {id: op3_fwd_to_gttp, label: OP3 fwd -> GTTP, body: op3, task: gttp, source: walk_forward}
  - {id: op3_gttp_to_bwd, label: OP3 GTTP -> bwd, body: op3, task: walk_backward, source: gttp}
learning:
  x: env_steps
  metrics: [actor_return, proposal_return, targets_reached]
  seeds: 4
  settings:
    model_finetune_adam_lr: 0.0001
    anneal_steps_op3_gttp_to_gttp: [125000, 250000, 500000, 1000000, 2000000]
    anneal_steps_ant_gttp_to_gttp: [15625, 31250, 62500, 125000, 250000]
    anneal_steps_op3_fwd_to_gttp: [125000, 250000, 500000, 1000000, 2000000]
    other_settings: the best from-scratch MPC+MPO+BC settings of the target task (fig2 / fig13)
  budgets:
    small:
      description: >-
        CI-sized (about 7 minutes on 2 cores): Ant GTTP -> GTTP, MPO+BC and
        MPC+MPO+BC from scratch, +Finetune, +Frozen, and MPO+BC with
        proposal transfer (M = 200 learner steps, most of this run's ~250:
        the better of the 50 and 200 that `small_all` sweeps, chosen once on
        this column), beta = 0.1, 3 seeds of 5k env steps of
        250-step episodes, 128-wide networks (the committed source assets'
        sizes), SMC with S = 100 (the paper's 250 at 2 cores' cost; C7 finds
        S matters little), H = 10, tau = 0.01. Early learning only.
      seeds: 3
      env_steps: 5000
      episode_length: 250
      eval_every: 2500
      eval_episodes: 2
      checkpoint_every: 5000
      columns: [ant_gttp_to_gttp]
      series: [mpo_bc, mpc_mpo_bc, finetune, frozen, mpo_bc_pt]
      bc_weight: [0.1]
      anneal_steps: {ant_gttp_to_gttp: [200]}
      planner: {samples: 100, horizon: 10}
      learned_model: {hidden: [128, 128], kinematics_hidden: [128, 128]}
      learner: &small_learner
        policy_hidden: [128, 128]
        critic_hidden: [128, 128]
        proposal_hidden: [128, 128]
        batch: 32
        action_samples: 10
        replay_capacity: 100000
    small_op3:
      description: >-
        The OP3 pairs C8's OP3 parts need, at the `small` settings (not run
        by CI; about 25 minutes on 2 cores, an OP3 job taking about 3): GTTP
        -> GTTP and forward walking -> GTTP, MPC+MPO+BC from scratch,
        +Finetune, +Frozen, and with proposal transfer (M = 200), 2 seeds of
        5k env steps. GTTP -> backward walking is in `small_all`.
      seeds: 2
      env_steps: 5000
      episode_length: 250
      eval_every: 2500
      eval_episodes: 2
      checkpoint_every: 5000
      columns: [op3_gttp_to_gttp, op3_fwd_to_gttp]
      series: [mpc_mpo_bc, finetune, frozen, mpc_mpo_bc_pt]
      bc_weight: [0.1]
      anneal_steps: {op3_gttp_to_gttp: [200], op3_fwd_to_gttp: [200]}
      planner: {samples: 100, horizon: 10}
      learned_model: {hidden: [128, 128], kinematics_hidden: [128, 128]}
      learner: *small_learner
    small_all:
      description: >-
        Every column and series at the `small` settings (hours on 2 cores).
      seeds: 3
      env_steps: 5000
      episode_length: 250
      eval_every: 2500
      eval_episodes: 2
      checkpoint_every: 5000
      bc_weight: [0.1]
      anneal_steps:
        ant_gttp_to_gttp: [50, 200]
        ant_fwd_to_gttp: [50, 200]
        ant_gttp_to_bwd: [50, 200]
        op3_gttp_to_gttp: [50, 200]
        op3_fwd_to_gttp: [50, 200]
        op3_gttp_to_bwd: [50, 200]
      planner: {samples: 100, horizon: 10}
      learned_model: {hidden: [128, 128], kinematics_hidden: [128, 128]}
      learner: *small_learner
    paper:
      description: >-
        The paper's settings (4 seeds, 1000-step episodes, batch 256, S = 250,
        the per-pair M sweeps of App. F.3; GTTP -> backward walking at the
        Ant's grid). The source assets must have the budget's network sizes:
        retrain them with `make pretrain` at matching sizes first. Cost:
        estimated by `mbrl run --dry-run` from this machine's one-thread `make bench` rates of 2026-12-18 (CPU only) as 12,815 days on 2 cores and 1,602 days on a 16-core node.
      seeds: 4
      env_steps: 20000000
      episode_length: 1000
      eval_every: 100000
      eval_episodes: 4
      checkpoint_every: 100000
      checkpoint_replay: false
      bc_weight: [0.1]
      anneal_steps:
        ant_gttp_to_gttp: [15625, 31250, 62500, 125000, 250000]
        ant_fwd_to_gttp: [15625, 31250, 62500, 125000, 250000]
        ant_gttp_to_bwd: [15625, 31250, 62500, 125000, 250000]
        op3_gttp_to_gttp: [125000, 250000, 500000, 1000000, 2000000]
        op3_fwd_to_gttp: [125000, 250000, 500000, 1000000, 2000000]
        op3_gttp_to_bwd: [125000, 250000, 500000, 1000000, 2000000]
  series:
    - {id: mpo_bc, label: MPO+BC, settings: {alpha: 1, beta: 0.1, p_plan: 0}}
    - {id: mpc_mpo_bc, label: MPC+MPO+BC, settings: {alpha: 1, beta: 0.1, p_plan: 0.5}}
    - {id: finetune, label: MPC+MPO+BC+Finetune, settings: {alpha: 1, beta: 0.1, p_plan: 0.5, model: fine_tuned}}
    - {id: frozen, label: MPC+MPO+BC+Frozen, settings: {alpha: 1, beta: 0.1, p_plan: 0.5, model: frozen}}
    - {id: mpo_bc_pt, label: MPO+BC + PT, settings: {alpha: 1, beta: 0.1, p_plan: 0, proposal: transferred}}
    - {id: mpc_mpo_bc_pt, label: MPC+MPO+BC + PT, settings: {alpha: 1, beta: 0.1, p_plan: 0.5, proposal: transferred}}
    - {id: finetune_pt, label: MPC+MPO+BC+Finetune + PT, settings: {alpha: 1, beta: 0.1, p_plan: 0.5, model: fine_tuned, proposal: transferred}}
    - {id: frozen_pt, label: MPC+MPO+BC+Frozen + PT, settings: {alpha: 1, beta: 0.1, p_plan: 0.5, model: frozen, proposal: transferred}}
claims:
  # Each claim is checked on those of its columns the budget runs (named in
  # its evidence): `small` decides the Ant GTTP -> GTTP parts, `small_op3`
  # the OP3 ones. Five thousand env steps are early learning: the verdicts
  # there are about the first curve points, the paper's about whole curves.
  - id: C8-model
    text: Transferring the model (frozen or fine-tuned) gives little over learning it anew. It fails if the ratio leaves 0.8-1.25; a broken transfer gives little too, so its control C8-model-loads must pass.
    kind: ratio
    rows: [finetune, frozen]
    baseline: mpc_mpo_bc
    columns: [op3_gttp_to_gttp, ant_gttp_to_gttp]
    metric: actor_return
    min_ratio: 0.8
    max_ratio: 1.25
    control: C8-model-loads
  - id: C8-model-loads
    text: >-
      Positive control of C8-model: the transferred model (frozen or
      fine-tuned) predicts the target task's replay better than the model
      learned anew alongside, so the transfer loaded a working model. It
      fails if its multi-step loss, over the run, is not below 0.8 of the
      model learned anew.
    kind: ratio
    rows: [finetune, frozen]
    baseline: mpc_mpo_bc
    columns: [op3_gttp_to_gttp, ant_gttp_to_gttp]
    metric: model_loss
    min_ratio: 0.0
    max_ratio: 0.8
  - id: C8-finetune
    text: A fine-tuned model beats a frozen one. It fails if fine-tuning is not 2 standard errors ahead.
    kind: beats
    rows: [finetune]
    baseline: frozen
    columns: [op3_gttp_to_gttp, op3_fwd_to_gttp]
    metric: actor_return
    min_gap_per_step: 0.0
    min_z: 2.0
  - id: C8-proposal-same-task
    text: Transferring the proposal GTTP -> GTTP speeds learning of MPC+MPO+BC. It fails if transfer is not 2 standard errors ahead over the first 5e7 steps (at the small budgets, the whole run).
    kind: beats
    rows: [mpc_mpo_bc_pt]
    baseline: mpc_mpo_bc
    columns: [op3_gttp_to_gttp, ant_gttp_to_gttp]
    metric: actor_return
    env_steps: [0, 5.0e7]
    min_gap_per_step: 0.0
    min_z: 2.0
  - id: C8-proposal-same-task-mpo-bc
    text: Transferring the proposal GTTP -> GTTP speeds learning of MPO+BC too. It fails if transfer is not 2 standard errors ahead over the first 5e7 steps.
    kind: beats
    rows: [mpo_bc_pt]
    baseline: mpo_bc
    columns: [op3_gttp_to_gttp, ant_gttp_to_gttp]
    metric: actor_return
    env_steps: [0, 5.0e7]
    min_gap_per_step: 0.0
    min_z: 2.0
  - id: C8-proposal-across-tasks
    text: >-
      Proposal transfer across tasks (forward walking -> GTTP, GTTP ->
      backward walking) hurts, most for the OP3. It fails if the transferred
      agent reaches 0.95 of the baseline; a broken transfer hurts too, so its
      control C8-proposal-same-task must pass.
    kind: ratio
    rows: [mpc_mpo_bc_pt]
    baseline: mpc_mpo_bc
    columns: [op3_fwd_to_gttp, op3_gttp_to_bwd]
    metric: actor_return
    min_ratio: 0.0
    max_ratio: 0.95
    control: C8-proposal-same-task
