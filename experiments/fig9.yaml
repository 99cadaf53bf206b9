# Figure 9: SMC planning with the ground-truth model on OP3 go-to-target-pose
# (temperature 0.01): return and targets reached against the number of samples
# (up to 25,600), one line per horizon.
entry: fig9
title: SMC with the ground-truth model vs samples and horizon, OP3 GTTP (tau = 0.01)
kind: figure
seed: 0
figure:
  x: samples
  log_x: true
  series_by: horizon
  metrics: [return, targets]
  best_agent: {op3_gttp: 730}

columns:
  - {id: op3_gttp, label: OP3 go-to-target-pose, body: op3, task: gttp, near_optimal: 730}

rows:
  - {id: gt_smc_gaussian, label: "SMC + Gaussian proposal", model: ground_truth, planner: smc, proposal: gaussian}
  - {id: gt_smc_pretrained, label: "SMC + pre-trained proposal", model: ground_truth, planner: smc, proposal: pretrained, needs: [pretrained_proposal]}
  - {id: gaussian, label: "Gaussian proposal", model: none, planner: none, proposal: gaussian}
  - {id: pretrained, label: "pre-trained proposal", model: none, planner: none, proposal: pretrained, needs: [pretrained_proposal]}

sweep:
  horizon: [10, 20, 30]
  samples: [100, 400, 1600, 6400, 25600]
  proposal_std: [1.0]
  temperature: [0.01]

budgets:
  paper:
    description: >-
      Samples from 100 to 25,600 at horizons 10, 20 and 30, 100 episodes of
      1000 steps (an episode ends when the OP3 falls). Cost estimated by `mbrl run --dry-run` from this machine's one-thread `make bench` rates of 2026-12-18 (CPU only) as 367 days on 2 cores and 138 days on a 16-core node.
    episodes: 100
    episode_length: 1000
  small:
    description: >-
      H = 5 and 10, S from 25 to 400, 3 episodes of at most 150 steps: a few
      minutes on 2 cores.
    episodes: 3
    episode_length: 150
    sweep:
      horizon: [5, 10]
      samples: [25, 100, 400]

claims:
  - id: C5-op3-gaussian
    text: >-
      On OP3 GTTP a Gaussian proposal fails even with many samples: SMC
      reaches a target in only 1-2 % of episodes (paper, up to 25,600
      samples). Here: at most 5 % of the episodes of every setting. It fails
      if SMC with a Gaussian reaches targets more often; a broken planner
      would pass it, so it is unsupported until its positive control
      C5-op3-pretrained (the same planner improving with a pre-trained
      proposal) passes.
    kind: reached_at_most
    rows: [gt_smc_gaussian]
    columns: [op3_gttp]
    max_fraction: 0.05
    control: C5-op3-pretrained
  - id: C5-op3-pretrained
    text: >-
      With a pre-trained proposal, SMC on OP3 GTTP improves with the number
      of samples. It fails if the return at the most samples is not 0.05 per
      step and 3 standard errors above that at the fewest.
    kind: increases
    rows: [gt_smc_pretrained]
    columns: [op3_gttp]
    min_gap_per_step: 0.05
    min_z: 3.0
    # Meaningful at `paper` (100 episodes per setting).
    known_failure:
      small: "3 episodes per setting leave standard errors of 16-28 per 150 steps (S = 400 earns 174.7 ± 16.1 against S = 25's 162.5 ± 27.7: 0.08 per step, 0.4 s.e.; S = 100 earns 143.5), with the committed OP3 GTTP proposal now from an agent that stands through the first target (0.19 per step alone over 1000 steps, docs/pretraining.md); the paper's curve is over 100 episodes and up to 25,600 samples"

