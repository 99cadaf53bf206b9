# `make pretrain`: the near-optimal agents of Table 1's columns and the
# pre-trained task-agnostic proposals distilled from them (Sec. 5.1, App. E):
# an MPO agent per column, its proposal (proprioception only) trained by BC
# on the executed actions alongside. `mbrl pretrain` trains (resuming), then
# writes assets/pretrained/<column>/{proposal,policy}.safetensors and a
# manifest (budget, env steps, evaluation return, config hash, revision).
entry: pretrain
title: Near-optimal agents and pre-trained proposals for Table 1
kind: learning
description: >-
  The paper pre-trains an MPO agent per task to near-optimal returns and
  distils a proprioception-only proposal from it. Here the agents are as
  strong as the budget allows on 2 cores; the manifests and docs/pretraining.md say
  how strong each is.
needs: [learning]
seed: 0
columns:
  - {id: ant_walk_forward,  label: Ant fwd,  body: ant, task: walk_forward}
  - {id: ant_walk_backward, label: Ant bwd,  body: ant, task: walk_backward}
  - {id: ant_gttp,          label: Ant GTTP, body: ant, task: gttp}
  - {id: op3_walk_forward,  label: OP3 fwd,  body: op3, task: walk_forward}
  - {id: op3_walk_backward, label: OP3 bwd,  body: op3, task: walk_backward}
  - {id: op3_gttp,          label: OP3 GTTP, body: op3, task: gttp}
learning:
  x: env_steps
  metrics: [actor_return, proposal_return]
  seeds: 1
  series:
    - {id: mpo, label: MPO, settings: {alpha: 1, beta: 0, p_plan: 0}}
  # The paper's near-optimal returns (Table 1: per 1000-step episode on
  # walking, per 500-step episode on GTTP) scaled to the `pretrain` budget's
  # 250-step episodes: a quarter on walking, a half on GTTP.
  reference: {ant_walk_forward: 395, ant_walk_backward: 395, ant_gttp: 325, op3_walk_forward: 120, op3_walk_backward: 142.5, op3_gttp: 182.5}
  budgets:
    pretrain:
      description: >-
        What the committed assets/pretrained/ came from: one seed per column,
        250-step episodes, small networks; the Ant walking columns get the most
        steps (about 15 minutes each on one core), the others about 7 minutes.
        A longer budget continues these runs (the run length is not part of a
        job's id).
      seeds: 1
      env_steps: 100000
      env_steps_per_column: {ant_walk_forward: 260000, ant_walk_backward: 260000}
      episode_length: 250
      eval_every: 20000
      eval_episodes: 2
      checkpoint_every: 20000
      checkpoint_replay: false
      learner: &small_learner
        policy_hidden: [128, 128]
        critic_hidden: [128, 128]
        proposal_hidden: [128, 128]
        batch: 32
        action_samples: 10
        replay_capacity: 100000
      # The pre-trained learned model of Table 1's "pre-trained model" rows:
      # data from the exported policy (its own samples, and with Gaussian
      # action noise of std 0.5 and 1 so that the model also sees the
      # actions a Gaussian proposal plans with), then the multi-step loss.
      model: &model
        episodes: 48
        held_out: 6
        episode_length: 250
        action_noise: [0.0, 0.5, 1.0]
        steps: 15000
        eval_horizon: 20
        learner: {hidden: [128, 128], kinematics_hidden: [128, 128], learning_rate: 1.0e-4, batch: 32, sequence: 10}
        # The OP3 falls within about 20-30 steps of these agents' (noisy)
        # actions: 48 episodes hold only about 1,000-1,400 steps. More episodes, until
        # the training part holds 10k steps, a larger held-out part, and a
        # shorter evaluation horizon (a window must fit in an episode).
        per_column:
          op3_walk_forward: &op3_model {min_steps: 10000, held_out: 60, eval_horizon: 10}
          op3_walk_backward: *op3_model
          op3_gttp: *op3_model
    strong:
      description: >-
        The strong agents: the paper's 1000-step walking episodes (Ant GTTP
        500), batch 128 at the paper's rate limit (8 actor steps per learner
        step walking, 16 GTTP), 128-128 networks, one seed per column, run
        in the background over several sittings (checkpoints every 20k env
        steps, replay refilled on resume; the run length is not part of a
        job's id, so a longer budget continues the run).
      seeds: 1
      env_steps: 1000000
      # Where the runs stand: raise these to continue them (1000000, the
      # budget's own: a run that is still training).
      env_steps_per_column: {ant_walk_forward: 440000, ant_walk_backward: 440000, ant_gttp: 620000, op3_walk_forward: 300402, op3_walk_backward: 1000000, op3_gttp: 120074}
      episode_length: 1000
      episode_length_per_column: {ant_gttp: 500}
      # The paper's near-optimal returns at its own episode lengths.
      reference: {ant_walk_forward: 1580, ant_walk_backward: 1580, ant_gttp: 650, op3_walk_forward: 480, op3_walk_backward: 570, op3_gttp: 730}
      eval_every: 20000
      eval_episodes: 2
      checkpoint_every: 20000
      checkpoint_replay: false
      learner:
        policy_hidden: [128, 128]
        critic_hidden: [128, 128]
        proposal_hidden: [128, 128]
        batch: 128
        action_samples: 10
        replay_capacity: 100000
      # The OP3's policy head starts as acme's does (mean 0, every joint at
      # its target 0, where the OP3 stands) with a small σ: under the
      # uniform start's random mean and σ ≈ 0.7 it fell within ~20 steps and
      # could not learn to stand. σ = 0.02, not 0.05: noise of 0.05 on the
      # leg joints alone topples the standing OP3 in a median 32 steps, 0.02
      # in 296 (`make op3-noise`; docs/pretraining.md).
      learner_per_column:
        op3_walk_forward: &op3_head {policy_head: {init: small, init_std: 0.02}}
        op3_walk_backward: *op3_head
        op3_gttp: *op3_head
      # The pre-trained learned model, as the paper's: trained by the agent's
      # learner in tandem with the policy and critic, one model step (batch
      # 256, T = 10) per learner step, on the agent's own replay over the
      # whole run (replay holds 1M steps, more than a run makes). 128-128,
      # not the paper's 256-256: a 256-256 step takes 2.4x as long, and the
      # model step would then be most of a run's time (docs/pretraining.md).
      model_in_tandem: true
      learned_model: {hidden: [128, 128], kinematics_hidden: [128, 128], learning_rate: 1.0e-4, batch: 256, sequence: 10}
      # `make pretrain` exports that model from the run's checkpoint and
      # measures its open-loop error on `held_out` fresh episodes of the
      # exported policy (with the action noise in turn); it trains no
      # further (`steps: 0`).
      model:
        data: agent_replay
        episodes: 48
        held_out: 6
        episode_length: 250
        action_noise: [0.0, 0.5, 1.0]
        steps: 0
        eval_horizon: 20
        per_column:
          op3_walk_forward: *op3_model
          op3_walk_backward: *op3_model
          op3_gttp: *op3_model
      # Data aggregation (`make aggregate`; a deviation from the paper,
      # docs/deviations.md): each round plans with SMC over the model as it
      # is (Table 1 `medium`'s settings), with each proposal in turn, adds
      # those episodes to the data and refits the model on them and on fresh
      # episodes of the exported policy (the run keeps no replay); into
      # assets/aggregated/, for Table 1's `ag_*` rows.
      aggregate:
        columns: [ant_walk_forward, ant_walk_backward]
        rounds: 8
        episodes: 6
        episode_length: 1000
        proposals: [pretrained, gaussian]
        horizon: 10
        samples: 250
        temperature: 0.1
        proposal_std: 1.0
        policy_episodes: 48
        policy_episode_length: 250
        action_noise: [0.0, 0.5, 1.0]
        steps: 1000
        batch: 256
        sequence: 10
        learning_rate: 1.0e-4
        held_out_every: 4
        eval_every: 250
        eval_windows: 512
        eval_horizon: 20
    ci:
      description: "A smoke test of `mbrl pretrain`, minutes: Ant forward walking only, 6k steps."
      seeds: 1
      env_steps: 6000
      episode_length: 250
      eval_every: 2000
      eval_episodes: 1
      checkpoint_every: 2000
      columns: [ant_walk_forward]
      learner: *small_learner
      model:
        episodes: 8
        held_out: 2
        episode_length: 100
        action_noise: [0.0, 0.5, 1.0]
        steps: 300
        eval_horizon: 10
        learner: {hidden: [128, 128], kinematics_hidden: [128, 128], learning_rate: 1.0e-4, batch: 32, sequence: 10}
