# Figure 8: SMC planning with the ground-truth model on the Ant walking tasks
# (temperature 0.1): return against the number of samples, with and without
# planning. Schema: see table1.yaml and experiments/README.md.
entry: fig8
title: SMC with the ground-truth model vs number of samples, Ant walking (tau = 0.1)
kind: figure
seed: 0
figure:
  x: samples
  log_x: true
  metrics: [return]
  # The paper's "best agent" level (Table 1's near-optimal agent).
  best_agent: {ant_walk_forward: 1580, ant_walk_backward: 1580}

columns:
  - {id: ant_walk_forward,  label: Ant walk forward,  body: ant, task: walk_forward,  near_optimal: 1580}
  - {id: ant_walk_backward, label: Ant walk backward, body: ant, task: walk_backward, near_optimal: 1580}

rows:
  - {id: gt_smc_gaussian, label: "SMC + Gaussian proposal", model: ground_truth, planner: smc, proposal: gaussian}
  - {id: gt_smc_pretrained, label: "SMC + pre-trained proposal", model: ground_truth, planner: smc, proposal: pretrained, needs: [pretrained_proposal]}
  - {id: gaussian, label: "Gaussian proposal", model: none, planner: none, proposal: gaussian}
  - {id: pretrained, label: "pre-trained proposal", model: none, planner: none, proposal: pretrained, needs: [pretrained_proposal]}

sweep:
  horizon: [30]
  samples: [50, 100, 200, 500, 1000, 2000]
  proposal_std: [1.0]
  temperature: [0.1]

budgets:
  paper:
    description: >-
      The paper's horizon (H = 30) and sample counts, 100 episodes of 1000 steps. Cost estimated by `mbrl run --dry-run` from this machine's one-thread `make bench` rates of 2026-12-18 (CPU only) as 13.7 days on 2 cores and 3.5 days on a 16-core node.
    episodes: 100
    episode_length: 1000
  small:
    description: >-
      H = 10, S from 10 to 300, 4 episodes of 100 steps: about a minute and a
      half on 2 cores.
    episodes: 4
    episode_length: 100
    sweep:
      horizon: [10]
      samples: [10, 30, 100, 300]

claims:
  - id: C5-gaussian-ant-walk
    text: >-
      On the Ant, more planner samples give more return (Fig. 8): SMC with the
      Gaussian proposal gains from the fewest to the most samples on both
      walking tasks (here: at least 0.1 m/s and 3 standard errors). It fails if more samples do not buy that much speed.
    kind: increases
    rows: [gt_smc_gaussian]
    columns: [ant_walk_forward, ant_walk_backward]
    min_gap_per_step: 0.1
    min_z: 3.0
