# Figure 20: the DM Control Suite's walker and humanoid (App. F.5). The
# paper names the figure and the tasks but its text ends before describing
# them: the settings here are our reconstruction. The bodies and the suite's
# walk rewards are dm_control's (`walker.py`, `humanoid.py`, from the
# dm-control wheel); the observation is this harness's egocentric
# proprioception plus the centre of mass velocity and the root's height,
# which the suite's rewards read (docs/learning.md, "DM Control Suite").
entry: fig20
title: DM Control Suite walker and humanoid - MPO vs MPC+MPO+BC (our reconstruction)
kind: learning
description: >-
  Learning from scratch on the suite's walker-walk and humanoid-walk:
  MPO against MPC+MPO+BC, the planner acting through a model learned
  alongside; solid the actor, dashed the amortised policy alone. Not in
  the text; our reconstruction.
needs: [learning, dm_control_suite]
columns:
  - {id: walker_walk, label: Walker walk, body: walker, task: walk}
  - {id: humanoid_walk, label: Humanoid walk, body: humanoid, task: walk}
learning:
  x: env_steps
  metrics: [actor_return, proposal_return]
  seeds: 4
  # The suite's rewards lie in [0, 1] per step, like the Ant's walking
  # speeds: the Ant walking planner's tau (0.1) and value bootstrapping.
  settings: {planner: smc, samples: 250, horizon: 10, temperature: 0.1, value_bootstrap: true}
  budgets:
    small:
      description: >-
        CI-sized: both columns, MPO and MPC+MPO+BC (beta = 0.1), 2 seeds of
        5k env steps of 250-step episodes (the suite's are 1000), SMC with
        S = 100, H = 10, tau = 0.1 and value bootstrapping, the model learned
        from scratch alongside, small networks. Early learning only.
      seeds: 2
      env_steps: 5000
      episode_length: 250
      eval_every: 2500
      eval_episodes: 2
      checkpoint_every: 5000
      bc_weight: [0.1]
      planner: {samples: 100, horizon: 10, temperature: 0.1, value_bootstrap: true}
      learned_model: {hidden: [128, 128]}
      learner:
        policy_hidden: [128, 128]
        critic_hidden: [128, 128]
        proposal_hidden: [128, 128]
        batch: 32
        action_samples: 10
        replay_capacity: 100000
    paper:
      description: >-
        The paper's agent settings (4 seeds, the suite's 1000-step
        episodes, acme-sized networks, batch 256, S = 250, H = 10) for 2e6
        env steps. Cost estimated by `mbrl run --dry-run` from this machine's one-thread `make bench` rates of 2026-12-18 (CPU only) as at least 110 days on 2 cores and at least 14 days on a 16-core node (the walker's and humanoid's stepping not benched).
      seeds: 4
      env_steps: 2000000
      episode_length: 1000
      eval_every: 50000
      eval_episodes: 4
      checkpoint_every: 100000
      checkpoint_replay: false
      planner: {temperature: 0.1, value_bootstrap: true}
  series:
    - {id: mpo, label: MPO, settings: {p_plan: 0, beta: 0}}
    - {id: mpc_mpo_bc, label: MPC+MPO+BC, settings: {p_plan: 0.5, beta: [0.001, 0.01, 0.1, 1.0]}}
claims:
  # Not a claim of the text, which does not describe Fig. 20: our reading
  # of what it would show if the paper's GTTP and walking findings carry
  # over (planning helps early on the harder body). Meaningful at `paper`.
  - id: F20-planning-helps-early
    text: (Our reading; the text states no claim for Fig. 20.) On the suite's walker and humanoid, MPC+MPO+BC's actor beats MPO's over the first 5e5 env steps, as planning with a learned model helps early on the paper's own tasks. It fails if MPC+MPO+BC is not 2 standard errors ahead.
    kind: beats
    rows: [mpc_mpo_bc]
    baseline: mpo
    columns: [walker_walk, humanoid_walk]
    metric: actor_return
    env_steps: [0, 5.0e5]
    min_gap_per_step: 0.0
    min_z: 2.0
    budgets: [paper]
