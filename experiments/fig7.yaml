# Figure 7: SMC planning with the ground-truth model on Ant go-to-target-pose
# (temperature 0.01): return and targets reached against the number of samples.
entry: fig7
title: SMC with the ground-truth model vs number of samples, Ant GTTP (tau = 0.01)
kind: figure
seed: 0
figure:
  x: samples
  log_x: true
  metrics: [return, targets]
  best_agent: {ant_gttp: 650}
  # The paper's Ant GTTP episodes taken as 500 steps (see table1's paper budget).
  paper_episode_length: 500

columns:
  - {id: ant_gttp, label: Ant go-to-target-pose, body: ant, task: gttp, near_optimal: 650}

rows:
  - {id: gt_smc_gaussian, label: "SMC + Gaussian proposal", model: ground_truth, planner: smc, proposal: gaussian}
  - {id: gt_smc_pretrained, label: "SMC + pre-trained proposal", model: ground_truth, planner: smc, proposal: pretrained, needs: [pretrained_proposal]}
  - {id: gaussian, label: "Gaussian proposal", model: none, planner: none, proposal: gaussian}
  - {id: pretrained, label: "pre-trained proposal", model: none, planner: none, proposal: pretrained, needs: [pretrained_proposal]}

sweep:
  horizon: [30]
  samples: [50, 100, 200, 500, 1000, 2000]
  proposal_std: [1.0]
  temperature: [0.01]

budgets:
  paper:
    description: >-
      The paper's horizon (H = 30) and sample counts, 100 episodes of 500 steps (10 s, as table1's Ant GTTP). Cost estimated by `mbrl run --dry-run` from this machine's one-thread `make bench` rates of 2026-12-18 (CPU only) as 3.4 days on 2 cores and 42 h on a 16-core node.
    episodes: 100
    episode_length: 500
  small:
    description: >-
      H = 10, S from 10 to 300, 5 episodes of 150 steps: about two minutes
      on 2 cores.
    episodes: 5
    episode_length: 150
    sweep:
      horizon: [10]
      samples: [10, 30, 100, 300]

claims:
  - id: C5-gaussian-ant-gttp
    text: >-
      On the Ant, more planner samples give more return (Fig. 7): SMC with the
      Gaussian proposal on go-to-target-pose gains from the fewest to the most
      samples (at least 0.05 reward per step and 3 standard errors); it fails if they do not. Only the
      paper budget can show it: a reached target adds 50 to an episode, so
      5 short episodes spread too much (small budget, S 10 -> 300:
      136 +- 12 -> 151 +- 13).
    kind: increases
    rows: [gt_smc_gaussian]
    columns: [ant_gttp]
    min_gap_per_step: 0.05
    min_z: 3.0
    budgets: [paper]
