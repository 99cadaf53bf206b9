# Figure 3: model and proposal transfer - GTTP -> GTTP, forward walking ->
# GTTP, GTTP -> backward walking (Ant, OP3). Sec. 5.3, App. F.3.
entry: fig3
title: Transfer of the model (frozen / fine-tuned) and of the proposal
kind: learning
description: >-
  Solid lines: model transfer (MPO+BC and MPC+MPO+BC, +Finetune, +Frozen);
  dashed: proposal transfer (a mixture of the reloaded task-agnostic proposal
  and the learned policy, the reloaded weight annealed 1 -> 0 over M learner
  steps). For GTTP -> GTTP both dynamics and FK models transfer, otherwise the
  dynamics model only.
needs: [learning, learned_model, planning_actor, transfer]
columns:
  - {id: op3_gttp_to_gttp, label: OP3 GTTP -> GTTP, body: op3, task: gttp}
  - {id: ant_gttp_to_gttp, label: Ant GTTP -> GTTP, body: ant, task: gttp}
  - {id: op3_fwd_to_gttp, label: OP3 fwd -> GTTP, body: op3, task: gttp}
  - {id: op3_gttp_to_bwd, label: OP3 GTTP -> bwd, body: op3, task: walk_backward}
learning:
  x: env_steps
  metrics: [actor_return, targets_reached]
  seeds: 4
  settings:
    model_finetune_adam_lr: 0.0001
    anneal_steps_op3_gttp_to_gttp: [125000, 250000, 500000, 1000000, 2000000]
    anneal_steps_ant_gttp_to_gttp: [15625, 31250, 62500, 125000, 250000]
    anneal_steps_op3_fwd_to_gttp: [125000, 250000, 500000, 1000000, 2000000]
  series:
    - {id: mpo_bc, label: MPO+BC}
    - {id: mpc_mpo_bc, label: MPC+MPO+BC}
    - {id: finetune, label: MPC+MPO+BC+Finetune, settings: {model: fine_tuned}}
    - {id: frozen, label: MPC+MPO+BC+Frozen, settings: {model: frozen}}
    - {id: proposal_transfer, label: MPC+MPO+BC + proposal transfer, settings: {proposal: transferred}}
claims:
  - id: C8-model
    text: Transferring the model (frozen or fine-tuned) gives little over learning it anew. It fails if the ratio leaves 0.8-1.25; a broken transfer gives little too, so its control C8-proposal-same-task must pass.
    kind: ratio
    rows: [finetune, frozen]
    baseline: mpc_mpo_bc
    columns: [op3_gttp_to_gttp, ant_gttp_to_gttp]
    metric: actor_return
    min_ratio: 0.8
    max_ratio: 1.25
    control: C8-proposal-same-task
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
    text: Transferring the proposal GTTP -> GTTP speeds learning. It fails if transfer is not 2 standard errors ahead over the first 5e7 steps.
    kind: beats
    rows: [proposal_transfer]
    baseline: mpc_mpo_bc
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
    rows: [proposal_transfer]
    baseline: mpc_mpo_bc
    columns: [op3_fwd_to_gttp, op3_gttp_to_bwd]
    metric: actor_return
    min_ratio: 0.0
    max_ratio: 0.95
    control: C8-proposal-same-task
