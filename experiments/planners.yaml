# Beyond the paper: SMC (Alg. 2), CEM (Alg. 3) and MPPI (src/planners/mppi.rs)
# with the ground-truth model and a Gaussian proposal on Ant walking and Ant
# GTTP, at equal compute: the x axis is model steps per action as each
# planner declares them (S × H for SMC, S × H × I for CEM and MPPI), and at
# every budget the three planners get the same number. The paper compares
# SMC and CEM at the settings it tuned for each, not at equal compute.
# Schema: see experiments/README.md.
entry: planners
title: SMC, CEM and MPPI at equal model steps per action, ground-truth model, Ant
kind: figure
seed: 0
figure:
  x: model_steps
  log_x: true
  metrics: [return]
  best_agent: {ant_walk_forward: 1580, ant_gttp: 650}
  # Table 1's reading of the paper's episodes: 1000 steps, 500 on Ant GTTP.
  paper_episode_length_per_column: {ant_gttp: 500}

columns:
  - {id: ant_walk_forward, label: Ant walk forward, body: ant, task: walk_forward, near_optimal: 1580}
  - {id: ant_gttp, label: Ant GTTP, body: ant, task: gttp, near_optimal: 650}

rows:
  - {id: gt_smc, label: SMC, model: ground_truth, planner: smc, proposal: gaussian}
  - {id: gt_cem, label: CEM, model: ground_truth, planner: cem, proposal: gaussian}
  - {id: gt_mppi, label: MPPI, model: ground_truth, planner: mppi, proposal: gaussian}
  - {id: gaussian, label: Gaussian proposal, model: none, planner: none, proposal: gaussian}

# H = 10 and I = 4 everywhere; SMC's τ and CEM's settings are Table 1's
# (`medium`: τ 0.1 walking, 0.01 GTTP; E 0.15, σ_init 1). MPPI's λ is its own
# row's (`temperature`: the weights are exp((R - max R) / λ) over whole
# H-step returns, not SMC's per-step advantages): λ = 0.01 on both columns
# (a row's keys override the column's), from a scan of 2 episodes of 100
# steps at S = 20, I = 2 (Ant walk forward, λ 0.01: 73, 0.03: 77, 0.1: 68,
# 0.3: 67, 1: 25, 10: 16; GTTP 0.01: 77, 0.03: 68, 0.1: 50, 0.3: 46): the
# best on GTTP and within the scan's noise of the best on walking.
sweep:
  horizon: [10]
  proposal_std: [1.0]
  temperature: [0.1]
  elite_fraction: [0.15]
  iterations: [4]
  init_std: [1.0]

budgets:
  medium:
    description: >-
      400, 1600 and 6400 model steps per action (SMC S = 40, 160, 640; CEM
      and MPPI S = 10, 40, 160 at I = 4), 3 episodes of 1000 steps (Ant GTTP
      500): 450M simulator steps in the paper's world; 1 h 45 min on 2
      cores here, beside other runs (docs/planners.md).
    episodes: 3
    episode_length: 1000
    per_column:
      ant_gttp: {episode_length: 500, sweep: {temperature: [0.01]}}
    per_row:
      gt_smc: {samples: [40, 160, 640]}
      gt_cem: {samples: [10, 40, 160]}
      gt_mppi: {samples: [10, 40, 160], temperature: [0.01]}
  small:
    description: >-
      100, 400 and 1600 model steps per action (SMC S = 10, 40, 160; CEM and
      MPPI S = 5, 20, 80 at I = 2), 2 episodes of 60 steps: about three
      minutes on 2 cores. Its claims are indicative only.
    episodes: 2
    episode_length: 60
    sweep:
      iterations: [2]
    per_column:
      ant_gttp: {sweep: {temperature: [0.01]}}
    per_row:
      gt_smc: {samples: [10, 40, 160]}
      gt_cem: {samples: [5, 20, 80]}
      gt_mppi: {samples: [5, 20, 80], temperature: [0.01]}

claims:
  - id: P1-more-compute
    text: >-
      Each planner earns more with more model steps per action on Ant
      walking: from the smallest budget to the largest, SMC, CEM and MPPI
      each gain at least 0.05 per step and 2 standard errors. It fails for a
      planner that cannot turn 16 times the compute into speed.
    kind: increases
    rows: [gt_smc, gt_cem, gt_mppi]
    columns: [ant_walk_forward]
    min_gap_per_step: 0.05
    min_z: 2.0
    budgets: [medium]
  - id: P2-smc-over-cem
    text: >-
      Table 1's order holds at equal compute: SMC, at its best budget, beats
      CEM at its best by 0.05 per step and 2 standard errors on both tasks.
      It fails if CEM, given as many model steps, matches SMC on either.
    kind: beats
    rows: [gt_smc]
    baseline: gt_cem
    columns: [ant_walk_forward, ant_gttp]
    min_gap_per_step: 0.05
    min_z: 2.0
    control: P1-more-compute
    budgets: [medium]
  - id: P3-mppi-matches-cem
    text: >-
      MPPI, which weighs every sample by exp(R / λ), earns at least 0.9 of
      CEM's return, which refits to its elites, at equal compute on both
      tasks (each at its best budget). It fails if MPPI falls more than a
      tenth short on either.
    kind: ratio
    rows: [gt_mppi]
    baseline: gt_cem
    columns: [ant_walk_forward, ant_gttp]
    min_ratio: 0.9
    max_ratio: 1000.0
    control: P1-more-compute
    budgets: [medium]
