# Figure 19: an ensemble of deterministic models vs a single one
# The paper names this figure (Sec. 5.2: "Figure 17 and Figure 18 compare
# deterministic models with PETS-style stochastic models (Chua et al., 2018)
# in our setting. Furthermore, in Figure 19 we report results using
# ensembles rather than a single model") but its text ends before
# describing it. OUR RECONSTRUCTION: the series, columns and budgets below
# are ours; the one statement of the paper checked is that these models do
# not change the picture in this setting.
entry: fig19
title: "Ensembles vs a single model (our reconstruction)"
kind: learning
description: >-
  Our reconstruction (the paper's text does not describe this figure).
  MPC+MPO+BC (beta = 0.1, SMC through a model learned from scratch alongside)
  with the deterministic structured model of App. C against an ensemble of 5 deterministic models (PETS's K = 5);
  MPO+BC without planning as the positive control. Solid: the actor; dashed:
  the policy's mean action alone.
needs: [learning, learned_model, planning_actor, ensembles]
columns:
  - {id: ant_gttp, label: Ant GTTP, body: ant, task: gttp}
  - {id: op3_gttp, label: OP3 GTTP, body: op3, task: gttp}
learning:
  x: env_steps
  metrics: [actor_return, proposal_return, targets_reached]
  seeds: 4
  settings:
    pets: >-
      Gaussian heads with learned soft-bounded log-variance (max 0.5, min -10
      at the start, 0.01 (sum max - sum min) in the loss), one-step NLL;
      trajectory sampling: each particle samples its next state; an ensemble
      of K networks, each on its own replay batch (bootstrap), particle i
      through member i mod K.
  budgets:
    small:
      description: >-
        Two cores' scale: the columns above, 2 seeds of 5k env steps of
        250-step episodes, SMC with S = 100, H = 10 (tau and value
        bootstrapping at the paper's per-task values), 128-wide networks,
        learner batch 32, the model's 256. Early learning only.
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
      description: The paper's learning settings (4 seeds, 1000-step episodes, batch 256, S = 250); cost estimated by `mbrl run --dry-run` from this machine's one-thread `make bench` rates of 2026-12-18 (CPU only) as 527 days on 2 cores and 68 days on a 16-core node.
      seeds: 4
      env_steps: 20000000
      episode_length: 1000
      eval_every: 100000
      eval_episodes: 4
      checkpoint_every: 100000
      checkpoint_replay: false
      bc_weight: [0.1]
  series:
    - {id: mpo_bc, label: MPO+BC, settings: {alpha: 1, beta: 0.1, p_plan: 0}}
    - {id: mpc_mpo_bc, label: MPC+MPO+BC (deterministic model), settings: {alpha: 1, beta: 0.1, p_plan: 0.5}}
    - {id: mpc_mpo_bc_ensemble, label: MPC+MPO+BC (ensemble of 5), settings: {alpha: 1, beta: 0.1, p_plan: 0.5, ensemble: 5}}
claims:
  # Both claims are about whole learning curves: meaningful at `paper`. At
  # `small` (2 seeds of 5k env steps) they are decided and reported, as
  # indicative verdicts.
  - id: F19-planning-helps
    text: >-
      Positive control: planning through the learned model helps the actor
      early (MPC+MPO+BC beats MPO+BC), so the machinery that compares models
      can see a difference. It fails if MPC+MPO+BC is not 2 standard errors
      ahead.
    kind: beats
    rows: [mpc_mpo_bc]
    baseline: mpo_bc
    columns: [ant_gttp, op3_gttp]
    metric: actor_return
    min_gap_per_step: 0.0
    min_z: 2.0
    budgets: [paper]
  - id: F19-ensemble
    text: >-
      Ensembles of models do not change the picture in this setting (the paper's
      statement): the actor's return with them is within 0.8-1.25 of the
      deterministic single model's. It fails outside that range; a broken
      comparison would find no difference too, so its control F19-planning-helps must
      pass.
    kind: ratio
    rows: [mpc_mpo_bc_ensemble]
    baseline: mpc_mpo_bc
    columns: [ant_gttp, op3_gttp]
    metric: actor_return
    min_ratio: 0.8
    max_ratio: 1.25
    budgets: [paper]
    control: F19-planning-helps
