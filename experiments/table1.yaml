# Table 1 of the paper: model-predictive control with fixed proposals
# (Sec. 5.1, App. F.1). Schema: experiments/README.md, `src/catalogue/schema.rs` (`EntryFile`).
#
# Each row is an agent (model x planner x proposal); each column a body and a
# task. `paper` holds the reported mean and standard error over 100 episodes
# at H = 30, S = 2000, the best setting of the sweep.
entry: table1
title: MPC with fixed proposals
seed: 0

columns:
  - {id: ant_walk_forward,  label: Ant fwd,  body: ant, task: walk_forward,  near_optimal: 1580}
  - {id: ant_walk_backward, label: Ant bwd,  body: ant, task: walk_backward, near_optimal: 1580}
  - {id: ant_gttp,          label: Ant GTTP, body: ant, task: gttp,          near_optimal: 650}
  - {id: op3_walk_forward,  label: OP3 fwd,  body: op3, task: walk_forward,  near_optimal: 480}
  - {id: op3_walk_backward, label: OP3 bwd,  body: op3, task: walk_backward, near_optimal: 570}
  - {id: op3_gttp,          label: OP3 GTTP, body: op3, task: gttp,          near_optimal: 730}

rows:
  - id: gaussian
    model: none
    planner: none
    proposal: gaussian
    paper:
      ant_walk_forward: [0, 1]
      ant_walk_backward: [0, 1]
      ant_gttp: [197, 2]
      op3_walk_forward: [5, 1]
      op3_walk_backward: [-14, 1]
      op3_gttp: [9, 1]
  - id: gt_cem_gaussian
    model: ground_truth
    planner: cem
    proposal: gaussian
    paper:
      ant_walk_forward: [780, 4]
      ant_walk_backward: [771, 4]
      ant_gttp: [400, 2]
      op3_walk_forward: [13, 1]
      op3_walk_backward: [11, 1]
      op3_gttp: [10, 1]
  - id: gt_smc_gaussian
    model: ground_truth
    planner: smc
    proposal: gaussian
    paper:
      ant_walk_forward: [717, 4]
      ant_walk_backward: [715, 4]
      ant_gttp: [378, 7]
      op3_walk_forward: [12, 1]
      op3_walk_backward: [10, 1]
      op3_gttp: [11, 1]
  - id: pt_cem_gaussian
    model: pretrained
    planner: cem
    proposal: gaussian
    needs: [learned_model]
    paper:
      ant_walk_forward: [280, 8]
      ant_walk_backward: [108, 12]
      ant_gttp: [365, 16]
      op3_walk_forward: [9, 1]
      op3_walk_backward: [3, 1]
      op3_gttp: [19, 2]
  - id: pt_smc_gaussian
    model: pretrained
    planner: smc
    proposal: gaussian
    needs: [learned_model]
    paper:
      ant_walk_forward: [231, 7]
      ant_walk_backward: [244, 8]
      ant_gttp: [411, 15]
      op3_walk_forward: [8, 1]
      op3_walk_backward: [-7, 1]
      op3_gttp: [15, 1]
  - id: pretrained
    model: none
    planner: none
    proposal: pretrained
    needs: [pretrained_proposal]
    paper:
      ant_walk_forward: [615, 7]
      ant_walk_backward: [693, 7]
      ant_gttp: [56, 1]
      op3_walk_forward: [277, 27]
      op3_walk_backward: [318, 35]
      op3_gttp: [36, 1]
  - id: gt_cem_pretrained
    model: ground_truth
    planner: cem
    proposal: pretrained
    needs: [pretrained_proposal]
    paper:
      ant_walk_forward: [1291, 33]
      ant_walk_backward: [1218, 35]
      ant_gttp: numerical_issues
      op3_walk_forward: [187, 12]
      op3_walk_backward: [275, 18]
      op3_gttp: numerical_issues
  - id: gt_smc_pretrained
    model: ground_truth
    planner: smc
    proposal: pretrained
    needs: [pretrained_proposal]
    paper:
      ant_walk_forward: [1064, 27]
      ant_walk_backward: [1207, 27]
      ant_gttp: [373, 9]
      op3_walk_forward: [112, 14]
      op3_walk_backward: [472, 23]
      op3_gttp: [178, 4]
  - id: pt_cem_pretrained
    model: pretrained
    planner: cem
    proposal: pretrained
    needs: [learned_model, pretrained_proposal]
    paper:
      ant_walk_forward: [1222, 41]
      ant_walk_backward: [1097, 62]
      ant_gttp: [349, 16]
      op3_walk_forward: [338, 39]
      op3_walk_backward: [462, 50]
      op3_gttp: [100, 5]
  - id: pt_smc_pretrained
    model: pretrained
    planner: smc
    proposal: pretrained
    needs: [learned_model, pretrained_proposal]
    paper:
      ant_walk_forward: [1177, 40]
      ant_walk_backward: [1095, 40]
      ant_gttp: [420, 14]
      op3_walk_forward: [247, 12]
      op3_walk_backward: [473, 17]
      op3_gttp: [170, 7]
  # The learned-model SMC rows again, over the model refit by data
  # aggregation (`make aggregate`: a deviation from the paper, whose model
  # learns from its agent's replay alone; docs/deviations.md). No paper
  # values: the paper has no such row. Ant walking only, where the
  # aggregated models are made.
  - id: ag_smc_pretrained
    model: aggregated
    planner: smc
    proposal: pretrained
    needs: [learned_model, pretrained_proposal, data_aggregation]
    columns: [ant_walk_forward, ant_walk_backward]
  - id: ag_smc_gaussian
    model: aggregated
    planner: smc
    proposal: gaussian
    needs: [learned_model, data_aggregation]
    columns: [ant_walk_forward, ant_walk_backward]

# The planner grid of App. F.1. Only the keys a row's planner uses are swept:
# no planner: proposal_std; SMC: + horizon, samples, temperature;
# CEM: + horizon, samples, elite_fraction, iterations, init_std.
sweep:
  horizon: [5, 10, 15, 20, 25, 30]
  samples: [50, 100, 200, 500, 1000, 2000]
  proposal_std: [0.5, 1.0, 2.0]
  temperature: [0.001, 0.01, 0.1]
  elite_fraction: [0.15, 0.3]
  iterations: [1, 2, 4]
  init_std: [0.1, 0.25, 0.5, 1.0]

budgets:
  paper:
    description: >-
      The paper's setting: H = 30, S = 2000, the rest of the F.1 grid swept,
      100 episodes of 1000 steps (500 on Ant GTTP). Cost estimated by `mbrl run --dry-run` from this machine's one-thread `make bench` rates of 2026-12-18 (CPU only) as 5,279 days on 2 cores and 660 days on a 16-core node.
    episodes: 100
    episode_length: 1000
    sweep: {horizon: [30], samples: [2000]}
    # Ant GTTP episodes of 10 s (the paper does not state the length; with
    # the first target under the agent the Gaussian alone earns 264 +- 3 over
    # them against the paper's 197 +- 2: docs/deviations.md).
    per_column:
      ant_gttp: {episode_length: 500}
  small:
    description: >-
      All six columns, H = 10, S = 100, 4 episodes of at most 150 steps (3 s
      of simulated time on the Ant, 4.5 s on the OP3; an OP3 episode ends
      when it falls). SMC: tau = 0.1 on walking, 0.01 on GTTP (the paper's
      best values, F.2 and Fig. 7). CEM: E = 0.3, I = 2, sigma_init = 0.5,
      except on Ant walking, where it runs E = 0.15, I = 4, sigma_init = 1,
      the best of the part of the F.1 grid that the `small_sweep` budget
      sweeps (chosen there once, not per run).
    episodes: 4
    episode_length: 150
    sweep:
      horizon: [10]
      samples: [100]
      proposal_std: [1.0]
      temperature: [0.1]
      elite_fraction: [0.3]
      iterations: [2]
      init_std: [0.5]
    per_column:
      ant_walk_forward:
        sweep: {elite_fraction: [0.15], iterations: [4], init_std: [1.0]}
      ant_walk_backward:
        sweep: {elite_fraction: [0.15], iterations: [4], init_std: [1.0]}
      ant_gttp:
        sweep: {temperature: [0.01]}
      op3_gttp:
        sweep: {temperature: [0.01]}
    # CEM with the pre-trained proposal runs, on every column, the setting
    # that won the Gaussian row's sweep on Ant walking (E = 0.15, sigma_init
    # = 1) but with I = 2, not 4, so that the table stays within CI's time
    # (at I = 4 this row alone took 40 % of it). The learned-model rows use
    # the same settings as their ground-truth rows.
    per_row:
      gt_cem_pretrained: {elite_fraction: [0.15], iterations: [2], init_std: [1.0]}
      pt_cem_pretrained: {elite_fraction: [0.15], iterations: [2], init_std: [1.0]}
  medium:
    description: >-
      Every row on all six columns at the paper's episode lengths (1000
      steps, 500 on Ant GTTP; an OP3 episode ends when it falls), H = 10,
      S = 250, 5 episodes, with the strong agents of `make pretrain
      PRETRAIN_BUDGET=strong` as the pre-trained parts. SMC: tau = 0.1 on
      walking, 0.01 on GTTP; CEM: E = 0.15, I = 4, sigma_init = 1 on Ant
      walking (the best cell of the `medium_cem_sweep` measured: at I = 2
      CEM stops walking after the first 100 steps; docs/world.md), with the
      pre-trained proposal at I = 2 as the small budget runs it, E = 0.3, I =
      2, sigma_init = 0.5 elsewhere. It took 2 h 15 min on 2 cores on the
      open plane at I = 2; in the paper's world the arena's solver about
      doubles the ground-truth rows' cost, and I = 4 doubles Ant walking's
      CEM rows: expect 4-5 hours.
    episodes: 5
    episode_length: 1000
    sweep:
      horizon: [10]
      samples: [250]
      proposal_std: [1.0]
      temperature: [0.1]
      elite_fraction: [0.3]
      iterations: [2]
      init_std: [0.5]
    per_column:
      ant_walk_forward:
        sweep: {elite_fraction: [0.15], iterations: [4], init_std: [1.0]}
      ant_walk_backward:
        sweep: {elite_fraction: [0.15], iterations: [4], init_std: [1.0]}
      ant_gttp:
        episode_length: 500
        sweep: {temperature: [0.01]}
      op3_gttp:
        sweep: {temperature: [0.01]}
    per_row:
      gt_cem_pretrained: {elite_fraction: [0.15], iterations: [2], init_std: [1.0]}
      pt_cem_pretrained: {elite_fraction: [0.15], iterations: [2], init_std: [1.0]}
  medium_world:
    description: >-
      The medium budget's settings on Ant walking, 1 episode: what each
      part of the world does to the ground-truth rows (docs/world.md). Run
      one part at a time with `--set world.walls=none`, `world.floor=body`,
      `world.solver=default` or `world.substeps=8`; `make world-suspects`
      runs them all.
    episodes: 1
    episode_length: 1000
    columns: [ant_walk_forward, ant_walk_backward]
    sweep:
      horizon: [10]
      samples: [250]
      proposal_std: [1.0]
      temperature: [0.1]
      elite_fraction: [0.15]
      iterations: [2]
      init_std: [1.0]
  medium_cem_sweep:
    description: >-
      Ground-truth CEM on Ant walking at the medium budget's H = 10, S = 250
      and 1000 steps, sweeping E in {0.15, 0.3}, I in {2, 4} and sigma_init in
      {0.25, 0.5, 1} (12 settings, 1 episode each): the sweep that chooses the
      medium budget's CEM setting on Ant walking. Table cells take the best
      setting. Run its CEM rows only (`make cem-sweep`).
    episodes: 1
    episode_length: 1000
    columns: [ant_walk_forward, ant_walk_backward]
    sweep:
      horizon: [10]
      samples: [250]
      proposal_std: [1.0]
      temperature: [0.1]
      elite_fraction: [0.15, 0.3]
      iterations: [2, 4]
      init_std: [0.25, 0.5, 1.0]
    per_row:
      gt_cem_pretrained: {elite_fraction: [0.15], iterations: [2], init_std: [1.0]}
      pt_cem_gaussian: {elite_fraction: [0.15], iterations: [2], init_std: [1.0]}
      pt_cem_pretrained: {elite_fraction: [0.15], iterations: [2], init_std: [1.0]}
  paper_ant:
    description: >-
      The paper's planner on Ant walking: H = 30, S = 2000, 1000 steps, tau
      = 0.1, sigma = 1; CEM at E = 0.15, I = 2, sigma_init = 1. 3 episodes
      for SMC, 1 for CEM. About an hour per SMC episode per core, two for
      CEM: run it in the background (`make paper-ant`, the ground-truth rows
      only); results land job by job, and a killed run resumes.
    episodes: 3
    episode_length: 1000
    columns: [ant_walk_forward, ant_walk_backward]
    episodes_per_row: {gt_cem_gaussian: 1, gt_cem_pretrained: 1, pt_cem_gaussian: 1, pt_cem_pretrained: 1}
    sweep:
      horizon: [30]
      samples: [2000]
      proposal_std: [1.0]
      temperature: [0.1]
      elite_fraction: [0.15]
      iterations: [2]
      init_std: [1.0]
  small_sweep:
    description: >-
      The small budget with CEM sweeping a part of the F.1 grid on Ant
      walking (E in {0.15, 0.3}, I in {2, 4}, sigma_init in {0.5, 1}; 16
      jobs per column, about 15 minutes on 2 cores), the sweep that chose
      the small budget's CEM setting. Table cells take the best setting.
    episodes: 6
    episode_length: 150
    sweep:
      horizon: [10]
      samples: [100]
      proposal_std: [1.0]
      temperature: [0.1]
      elite_fraction: [0.3]
      iterations: [2]
      init_std: [0.5]
    per_column:
      ant_walk_forward:
        sweep: {elite_fraction: [0.15, 0.3], iterations: [2, 4], init_std: [0.5, 1.0]}
      ant_walk_backward:
        sweep: {elite_fraction: [0.15, 0.3], iterations: [2, 4], init_std: [0.5, 1.0]}
      ant_gttp:
        sweep: {temperature: [0.01]}
      op3_gttp:
        sweep: {temperature: [0.01]}
    per_row:
      gt_cem_pretrained: {elite_fraction: [0.15], iterations: [2], init_std: [1.0]}
      pt_cem_pretrained: {elite_fraction: [0.15], iterations: [2], init_std: [1.0]}
  small_warm:
    description: >-
      The small budget's Ant walking columns with CEM warm-started from the
      previous plan shifted by one step (not in Alg. 3; MJPC and mbrl-lib do
      it): what a warm start does to CEM at this budget.
    episodes: 6
    episode_length: 150
    columns: [ant_walk_forward, ant_walk_backward]
    sweep:
      horizon: [10]
      samples: [100]
      proposal_std: [1.0]
      temperature: [0.1]
      elite_fraction: [0.15, 0.3]
      iterations: [2, 4]
      init_std: [0.5, 1.0]
      warm_start: [true]
  small_fall:
    description: >-
      The small budget's OP3 columns with particles that fall earning no
      further reward in the planners (the paper does not say whether its
      planners stop scoring fallen particles).
    episodes: 6
    episode_length: 150
    columns: [op3_walk_forward, op3_walk_backward, op3_gttp]
    sweep:
      horizon: [10]
      samples: [100]
      proposal_std: [1.0]
      temperature: [0.1]
      elite_fraction: [0.3]
      iterations: [2]
      init_std: [0.5]
      fall_termination: [true]
    per_column:
      op3_gttp:
        sweep: {temperature: [0.01]}

claims:
  - id: C1-ant
    text: >-
      Planning with the ground-truth simulator and a zero-mean Gaussian
      proposal helps a lot on the Ant walking tasks: both planners beat the
      Gaussian proposal alone by a wide margin (paper: 0 -> ~750 over 1000
      steps). At the small budget (S = 100, H = 10) a wide margin is taken
      as at least 0.1 m/s more speed along the corridor, and 3 standard
      errors. It fails if either planner walks no faster than random
      actions, e.g. a planner that ignores its reward.
    kind: beats
    rows: [gt_cem_gaussian, gt_smc_gaussian]
    baseline: gaussian
    columns: [ant_walk_forward, ant_walk_backward]
    min_gap_per_step: 0.1
    min_z: 3.0
    known_failure:
      medium: "SMC walks (0.51 per step more than random actions on Ant forward), but CEM at this budget's setting on Ant walking (E = 0.15, I = 2, sigma_init = 1) walks at 0.07-0.10 per step over 1000 steps (91 ± 12 and 85 ± 8), under the 0.1 needed, where at `small` (I = 4, the `small_sweep` budget's best, over 150 steps) it walks at 0.46; measured since on one episode (docs/world.md): it is the iterations, CEM at I = 4 walks at 0.44 per step over 1000 steps on Ant forward in the corridor, so this budget now runs I = 4 there; this reason describes the last run at I = 2, on the open plane, until the table is rerun"
  - id: C1-op3
    text: >-
      With a Gaussian proposal, planning with the ground truth does not help
      on the OP3: both planners stay far below the near-optimal agent on all
      three OP3 tasks (paper: at most 13 vs 480-730). Here: at most a quarter
      of the near-optimal return per step (the paper's returns taken over
      1000-step episodes). It fails if a planner gets the OP3 walking or
      matching poses at a quarter of the near-optimal rate; a broken planner
      would pass it, so its positive control C1-ant (the same planners
      helping on the Ant) must pass too.
    kind: below_near_optimal
    rows: [gt_cem_gaussian, gt_smc_gaussian]
    columns: [op3_walk_forward, op3_walk_backward, op3_gttp]
    max_fraction: 0.25
    paper_episode_length: 1000
    control: C1-ant
  - id: C2
    text: >-
      Planning with a pre-trained task-agnostic proposal far exceeds both the
      Gaussian-proposal planner and the proposal alone (paper, Ant walking:
      615 -> 1291). It fails if planning adds less than 0.2 per step over the
      proposal alone.
    kind: beats
    rows: [gt_cem_pretrained, gt_smc_pretrained]
    baseline: pretrained
    columns: [ant_walk_forward, ant_walk_backward]
    min_gap_per_step: 0.2
    min_z: 3.0
    known_failure:
      small: "4 episodes of 150 steps: SMC with the pre-trained proposal adds 0.38 and 0.46 per step to the proposal alone on Ant walking (3.5 and 2.0 s.e.: the proposal alone varies from episode to episode, ± 11 and ± 35), but CEM at S = 100, I = 2 earns less than the proposal alone (-0.09 and -0.52 per step): two refits of 15 elites pull its plan away from the proposal's actions, which this budget does not resolve against the paper's I and S"
      medium: "with the paper-world agents, ground-truth SMC with the proposal adds 1.21 and 0.84 per step to the proposal alone on Ant walking (1611 ± 10 against 399 ± 446, 1662 ± 94 against 825 ± 235), at 2.7 s.e. forward only because the task-agnostic proposal alone walks the wrong way in two of five episodes (-950, -382); CEM with the proposal at I = 2 earns 302 and 247, below the proposal alone: over 1000 steps two iterations stop it walking after the first hundred steps (docs/world.md, CEM over 1000 steps), and the budget runs this row at I = 2 as the small one does"
  - id: C2-vs-gaussian-planner
    text: >-
      The same planners with the pre-trained proposal beat them with the
      Gaussian one. It fails if the pre-trained proposal adds less than 0.1
      per step to SMC.
    kind: beats
    rows: [gt_smc_pretrained]
    baseline: gt_smc_gaussian
    columns: [ant_walk_forward, ant_walk_backward, op3_walk_forward, op3_walk_backward]
    min_gap_per_step: 0.1
    min_z: 3.0
    known_failure:
      small: "it passes on Ant walking (13.9 and 32.1 s.e.) and on OP3 forward (0.44 per step, 11.3 s.e.: 77 against 11 per 150 steps, its proposal from the agent that walks, docs/pretraining.md); the committed OP3 backward proposal comes from an agent that falls (0.004 per step alone over 1000 steps, the paper's 0.32), and SMC with it earns what SMC with the Gaussian does (13 against 13), where the claim is about proposals distilled from near-optimal agents"
      medium: "on Ant walking it passes with the paper-world agents: the proposal adds 1.00 and 1.02 per step to ground-truth SMC (1611 against 614, 1662 against 638; 49 and 11 s.e.); on the OP3 it fails (0.002 and −0.003 per step, under the OP3's positive pose term): the committed OP3 proposals, trained under the old term, fall within about 20 steps"
  - id: C3
    text: >-
      A pre-trained learned model plans about as well as the ground truth when
      the proposal is good (paper: 1177 vs 1064 on Ant forward). It fails if
      the learned model's return is outside 0.7-1.4 of the ground truth's.
    kind: ratio
    rows: [pt_smc_pretrained]
    baseline: gt_smc_pretrained
    columns: [ant_walk_forward, ant_walk_backward, ant_gttp]
    min_ratio: 0.7
    max_ratio: 1.4
    # Two broken agents would be alike too: the ground-truth planners must
    # beat random actions.
    control: C1-ant
    # Meaningful with a model trained on near-optimal agents' data (`make
    # pretrain` at a budget that makes them), at the `paper` budget.
    known_failure:
      medium: "with the paper-world agents' tandem models the learned model plans at 0.61 and 0.65 of the ground truth on Ant walking (985 ± 50 against 1611 ± 10, 1074 ± 169 against 1662 ± 94), near the paper's learned rows (1177, 1095) but against a ground truth half as much again as the paper's, and 2.5 and 1.3 times the proposal alone; on Ant GTTP, with the first target under the agent and the model learned in tandem with its 620k agent, it plans at 1.03 of the ground truth (334 ± 4 against 324 ± 31; 2026-12-25): docs/learned-model.md, Table 1 at medium"
  - id: C3-aggregated
    text: >-
      C3 over the model refit on its planner's own episodes (data
      aggregation, a deviation: the paper's model learns from its agent's
      replay alone): it fails if the learned model's return is outside
      0.7-1.4 of the ground truth's on Ant walking.
    kind: ratio
    rows: [ag_smc_pretrained]
    baseline: gt_smc_pretrained
    columns: [ant_walk_forward, ant_walk_backward]
    min_ratio: 0.7
    max_ratio: 1.4
    control: C1-ant
    known_failure:
      medium: "the refit models (`make aggregate`, 8 rounds) plan at 0.57 and 0.80 of the ground truth with the proposal (925 ± 59 against 1611 ± 10, 1329 ± 105 against 1662 ± 94): backward the refit lifts the tandem model's 0.65 past the range, forward it stays at the tandem model's 0.61 within the noise, against a ground truth half as much again as the paper's; with a Gaussian the refit models earn 0.30 and 0.24 of the ground truth (the tandem ones 0.04 and 0.06): docs/learned-model.md, Data aggregation"
  - id: C4
    text: >-
      SMC and CEM perform similarly (paper, ground truth + Gaussian, Ant
      walking: 717 vs 780, a ratio of 0.92). Checked at every budget: at
      the small one CEM runs the setting the `small_sweep` budget found best
      on a part of the F.1 grid (E, I, sigma_init). It fails if SMC's return is outside 0.7-1.4 of CEM's;
      two broken planners would be similar too, so its positive control
      C1-ant (both planners beating random actions) must pass.
    kind: ratio
    rows: [gt_smc_gaussian]
    baseline: gt_cem_gaussian
    columns: [ant_walk_forward, ant_walk_backward]
    min_ratio: 0.7
    max_ratio: 1.4
    control: C1-ant
    known_failure:
      medium: "this budget runs CEM on Ant walking at E = 0.15, I = 2, sigma_init = 1, not the `small_sweep` budget's best (I = 4), and over 1000 steps that CEM walks at 0.08-0.09 per step where SMC walks at 0.5 (ratios of 5.6 and 6.3); its control C1-ant fails for the same reason (the budget now runs I = 4 on Ant walking: docs/world.md; this reason describes the last run, at I = 2, on the open plane)"
  - id: C4-gttp-gaussian
    text: >-
      On GTTP SMC slightly outperforms CEM: with the pre-trained model and
      the Gaussian proposal on Ant GTTP (paper: 411 +- 15 vs 365 +- 16, a
      gap of 0.046 per step and 2.1 standard errors). It fails if SMC is
      not ahead by 0.02 per step and 2 standard errors.
    kind: beats
    rows: [pt_smc_gaussian]
    baseline: pt_cem_gaussian
    columns: [ant_gttp]
    min_gap_per_step: 0.02
    min_z: 2.0
    # The paper's own gap is 2.1 s.e. over 100 episodes: meaningful at `paper`.
    known_failure:
      small: "a gap of 2 s.e. over 100 episodes (the paper's) is about 0.4 s.e. over the small budget's 4 episodes, so the budget cannot resolve it (here 0.10 per step at 1.4 s.e.); the committed Ant GTTP model learned in tandem with an agent that reaches 0.1 targets an episode (docs/pretraining.md), where the paper's agent is near-optimal"
      medium: "with the first target under the agent and Ant GTTP's model learned in tandem with its 620k agent (2026-12-25): SMC 364 ± 23 against CEM 356 ± 17 over 500 steps (0.016 per step, 0.3 s.e.; the paper: 411 ± 15 against 365 ± 16, 0.09 per step at 2.1 s.e. over 100 episodes): 5 episodes leave standard errors of 17-23 against the paper's gap of 46, and that agent reaches 0.1 targets an episode where the paper's is near-optimal"
  - id: C4-gttp-pretrained
    text: >-
      On GTTP SMC slightly outperforms CEM: with the pre-trained model and
      the pre-trained proposal on Ant and OP3 GTTP (paper: 420 +- 14 vs
      349 +- 16, and 170 +- 7 vs 100 +- 5). It fails if SMC is not ahead by
      0.02 per step and 2 standard errors on both.
    kind: beats
    rows: [pt_smc_pretrained]
    baseline: pt_cem_pretrained
    columns: [ant_gttp, op3_gttp]
    min_gap_per_step: 0.02
    min_z: 2.0
    # Meaningful at `paper` (100 episodes) with near-optimal pre-trained parts.
    known_failure:
      small: "on OP3 GTTP it passes (SMC 110 ± 4 against CEM's 6 ± 1 per 150 steps, 25.5 s.e.: with the parts of the agent that stands through the first target, docs/pretraining.md); on Ant GTTP CEM is ahead (112 ± 7 against 104 ± 3, 1.0 s.e.), where 4 episodes leave standard errors of 3-7 against a gap of a few, and the committed Ant GTTP parts come from an agent that reaches 0.1 targets an episode where the paper's is near-optimal"
      medium: "with the first target under the agent and the parts exported on 2026-12-25: on OP3 GTTP it passes (SMC 216 ± 61 against CEM 5 ± 0 over 1000 steps, 3.5 s.e.); on Ant GTTP SMC and CEM are level (334 ± 4 against 333 ± 23 over 500 steps, 0.1 s.e.; the paper: 420 ± 14 against 349 ± 16), with parts from an agent that reaches 0.1 targets an episode where the paper's is near-optimal"
