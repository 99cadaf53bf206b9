//! How well a learned model ranks the rollouts a planner chooses between.
//!
//! At states of one of the job's episodes, acted in by the proposal alone
//! or by the job's own planner over the learned model, the proposal is rolled closed loop through one model for `S` sequences of
//! `H` actions (as the planner's particles sample them) and each sequence
//! is replayed open loop through the other: generated in the ground truth,
//! the audit measures how the learned model ranks realistic sequences;
//! generated in the learned model (as the planner does), how good in the
//! simulator the sequences are that the planner chooses between. A model
//! that plans well ranks the sequences as the ground truth does, and the
//! sequences it rates best are good in the simulator: the audit reports the
//! rank correlation of the two returns, the true return of the model's
//! pick, and the per-step reward error along the horizon. A planner that
//! exploits model error shows as a model-predicted return of its pick far
//! above that pick's true return.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use crate::env::Env;
use crate::evaluation_agent::{proposal_for, EvaluationAgent};
use crate::job::{EvalSpec, Key, ModelKind};
use crate::models::learned::open_loop::{open_loop_error, Episode};
use crate::models::learned::weights::OpenLoopError;
use crate::models::learned::ProprioIndex;
use crate::models::{GroundTruth, LearnedModel, Model, RootView};
use crate::runner::{agent_seed, derive_seed, episode_seed};
use crate::planners::fill_rows;
use crate::proposals::Proposal;
use crate::tasks::Reward;
use crate::Error;

/// What one audited state gives.
#[derive(Clone, Debug, Default)]
pub struct StateAudit {
    pub step: usize,
    /// The episode's reward over the steps from this audited state to the next.
    pub segment_return: f64,
    /// The world's z axis in the root frame, its z component: 1 upright, −1 upside down.
    pub upright: f64,
    /// Spearman's rank correlation between the true and the predicted returns.
    pub rank_correlation: f64,
    pub true_mean: f64,
    pub predicted_mean: f64,
    /// The true and predicted return of the sequence the model rates best.
    pub pick_true: f64,
    pub pick_predicted: f64,
    /// The best true return among the sequences.
    pub true_best: f64,
    /// Per step of the horizon: mean and root-mean-square of predicted − true reward.
    pub reward_bias: Vec<f64>,
    pub reward_rms: Vec<f64>,
}

/// Who acts in the episode whose states are audited.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum Actor {
    /// The job's proposal alone.
    Proposal,
    /// The job's own agent: its planner over the learned model.
    Planner,
    /// The job's planner, with its settings and proposal, over the ground
    /// truth: the states where a planner that sees the true outcome goes.
    TruthPlanner,
}

/// Which model the proposal chooses the sequences in, closed loop.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum Generator {
    Truth,
    Learned,
}

/// The audit of a job's learned model.
#[derive(Clone, Debug)]
pub struct Audit {
    pub actor: Actor,
    pub generator: Generator,
    pub horizon: usize,
    pub samples: usize,
    pub states: Vec<StateAudit>,
    /// The model's open-loop error along the audited episode itself (its
    /// states and the actions taken, windows of H steps), in units of each
    /// number's standard deviation over that episode; none where the
    /// episode holds no such window.
    pub open_loop: Option<OpenLoopError>,
}

/// Which episode of the job, and how its states are audited.
#[derive(Clone, Copy, Debug)]
pub struct AuditOptions {
    /// The job's episode: its seed and, with the planner acting, its agent's random stream, as the runner draws them.
    pub episode: usize,
    pub states: usize,
    pub every: usize,
    pub actor: Actor,
    pub generator: Generator,
}

/// Audits `job`'s learned model at `states` states, `every` steps apart, of its episode `episode`.
pub fn audit(job: &EvalSpec, o: AuditOptions) -> Result<Audit, Error> {
    let AuditOptions { episode, states, every, actor, generator } = o;
    if job.model.learned_dir(&job.column).is_none() {
        return Err(Error::Job(format!("row {}: the audit needs a row that plans with a learned model (pre-trained or aggregated) (its model is {:?})", job.row, job.model)));
    }
    let settings = &job.params.settings;
    let (Some(horizon), Some(samples)) = (settings.count(Key::Horizon), settings.count(Key::Samples)) else {
        return Err(Error::Job(format!("row {}: the audit needs a planning row", job.row)));
    };
    let body = job.body.load_in(job.world.as_ref())?;
    let task = job.task.make(body.as_ref())?;
    let mut env = Env::new(body.clone(), task.clone());
    let proposal = proposal_for(job, &env)?;
    let mut learned = LearnedModel::pretrained(&job.model.learned_dir(&job.column).expect("checked above"), body.as_ref(), env.layout())?;
    let mut truth = GroundTruth::for_current_pool(body.clone(), task.clone());
    let reward = task.planner_reward();
    // The audit's own draws come from a stream apart from the agent's, so
    // that the audited episode is the job's episode `episode`.
    let mut rng = ChaCha8Rng::seed_from_u64(derive_seed(&[&job.config_hash(), "audit", &episode.to_string()]));
    let mut agent_rng = ChaCha8Rng::seed_from_u64(agent_seed(job, episode));
    env.reset(episode_seed(job, episode));
    let z_axis = ProprioIndex::of(body.proprio_layout()).z_axis;
    let mut agent = match actor {
        Actor::Proposal => None,
        Actor::Planner => Some(EvaluationAgent::for_job(job, &env)?),
        Actor::TruthPlanner => Some(EvaluationAgent::for_job(&EvalSpec { model: ModelKind::GroundTruth, ..job.clone() }, &env)?),
    };
    let mut episode_data = Episode { obs: env.obs().to_vec(), proprio: vec![], actions: vec![], achieved: vec![] };
    let mut action = vec![0.0; body.action_len()];
    let parts = Parts { proposal: proposal.as_ref(), reward: reward.as_ref(), horizon, samples, generator };
    let mut out: Vec<StateAudit> = Vec::with_capacity(states);
    for step in 0..states * every {
        if step % every == 0 {
            let mut a = parts.audit_state(&env, &mut truth, &mut learned, &mut rng);
            a.step = step;
            a.upright = env.obs()[z_axis + 2];
            out.push(a);
        }
        match agent.as_mut() {
            Some(agent) => {
                agent.act(&env, &mut agent_rng, &mut action);
            }
            None => proposal.sample(env.obs(), &mut agent_rng, &mut action),
        }
        let stepped = env.step(&action);
        if let Some(last) = out.last_mut() {
            last.segment_return += stepped.reward;
        }
        episode_data.actions.extend_from_slice(&action);
        episode_data.achieved.push(stepped.achieved);
        episode_data.obs.extend_from_slice(env.obs());
        if stepped.terminated {
            break;
        }
    }
    let open_loop = open_loop_error(&mut learned, env.layout(), std::slice::from_ref(&episode_data), horizon).ok();
    Ok(Audit { actor, generator, horizon, samples, states: out, open_loop })
}

struct Parts<'a> {
    proposal: &'a dyn Proposal,
    reward: &'a dyn Reward,
    horizon: usize,
    samples: usize,
    generator: Generator,
}

/// Per-step rewards of `samples` rows rolled through `model`: when `plans`
/// is empty the proposal chooses (closed loop) and the actions are written
/// into it; otherwise its actions are replayed.
fn roll(model: &mut dyn Model, root: &RootView<'_>, p: &Parts<'_>, plans: &mut Vec<f64>, rng: &mut ChaCha8Rng) -> Vec<f64> {
    let (s, h, al, ol) = (p.samples, p.horizon, model.action_len(), model.obs_len());
    let mut state = vec![];
    model.root_state(root, &mut state);
    let sl = state.len();
    let (mut states, mut obs) = (vec![0.0; s * sl], vec![0.0; s * ol]);
    fill_rows(&mut states, &state);
    fill_rows(&mut obs, root.obs);
    let (mut next, mut actions) = (vec![0.0; s * ol], vec![0.0; s * al]);
    let choose = plans.is_empty();
    if choose {
        plans.resize(s * h * al, 0.0);
    }
    let mut rewards = vec![0.0; s * h];
    for t in 0..h {
        if choose {
            p.proposal.sample_batch(&obs, rng, &mut actions);
        }
        for k in 0..s {
            let plan = &mut plans[(k * h + t) * al..(k * h + t + 1) * al];
            if choose {
                plan.copy_from_slice(&actions[k * al..(k + 1) * al]);
            } else {
                actions[k * al..(k + 1) * al].copy_from_slice(plan);
            }
        }
        let terminal: Vec<bool> = states.chunks(sl).map(|st| model.terminal(st)).collect();
        model.step(&mut states, &actions, &mut next);
        for k in 0..s {
            if !terminal[k] {
                rewards[k * h + t] = p.reward.reward(&obs[k * ol..(k + 1) * ol], &actions[k * al..(k + 1) * al], &next[k * ol..(k + 1) * ol]);
            }
        }
        std::mem::swap(&mut obs, &mut next);
    }
    rewards
}

impl Parts<'_> {
    fn audit_state(&self, env: &Env, truth: &mut GroundTruth, learned: &mut LearnedModel, rng: &mut ChaCha8Rng) -> StateAudit {
        let mut physics = vec![];
        let root = RootView::of_env(env, &mut physics);
        let mut plans = vec![];
        let (true_r, pred_r) = match self.generator {
            Generator::Truth => {
                let t = roll(truth, &root, self, &mut plans, rng);
                (t, roll(learned, &root, self, &mut plans, rng))
            }
            Generator::Learned => {
                let p = roll(learned, &root, self, &mut plans, rng);
                (roll(truth, &root, self, &mut plans, rng), p)
            }
        };
        let (s, h) = (self.samples, self.horizon);
        let sum = |r: &[f64], k: usize| r[k * h..(k + 1) * h].iter().sum::<f64>();
        let true_ret: Vec<f64> = (0..s).map(|k| sum(&true_r, k)).collect();
        let pred_ret: Vec<f64> = (0..s).map(|k| sum(&pred_r, k)).collect();
        let pick = (0..s).max_by(|&a, &b| pred_ret[a].total_cmp(&pred_ret[b])).unwrap_or(0);
        let mean = |x: &[f64]| x.iter().sum::<f64>() / x.len().max(1) as f64;
        let (pred_r, true_r) = (&pred_r, &true_r);
        let err_at = |t: usize| (0..s).map(move |k| pred_r[k * h + t] - true_r[k * h + t]);
        StateAudit {
            step: 0,
            segment_return: 0.0,
            upright: 0.0,
            rank_correlation: spearman(&true_ret, &pred_ret),
            true_mean: mean(&true_ret),
            predicted_mean: mean(&pred_ret),
            pick_true: true_ret[pick],
            pick_predicted: pred_ret[pick],
            true_best: true_ret.iter().copied().fold(f64::NEG_INFINITY, f64::max),
            reward_bias: (0..h).map(|t| err_at(t).sum::<f64>() / s as f64).collect(),
            reward_rms: (0..h).map(|t| (err_at(t).map(|e| e * e).sum::<f64>() / s as f64).sqrt()).collect(),
        }
    }
}

/// Ranks, ties averaged.
fn ranks(x: &[f64]) -> Vec<f64> {
    let mut order: Vec<usize> = (0..x.len()).collect();
    order.sort_by(|&a, &b| x[a].total_cmp(&x[b]));
    let mut r = vec![0.0; x.len()];
    let mut i = 0;
    while i < order.len() {
        let mut j = i;
        while j + 1 < order.len() && x[order[j + 1]] == x[order[i]] {
            j += 1;
        }
        for &o in &order[i..=j] {
            r[o] = (i + j) as f64 / 2.0;
        }
        i = j + 1;
    }
    r
}

/// Spearman's rank correlation; 0 when either side is constant.
pub fn spearman(a: &[f64], b: &[f64]) -> f64 {
    let (ra, rb) = (ranks(a), ranks(b));
    let n = ra.len() as f64;
    let (ma, mb) = (ra.iter().sum::<f64>() / n, rb.iter().sum::<f64>() / n);
    let cov: f64 = ra.iter().zip(&rb).map(|(x, y)| (x - ma) * (y - mb)).sum();
    let (va, vb): (f64, f64) = (ra.iter().map(|x| (x - ma).powi(2)).sum(), rb.iter().map(|y| (y - mb).powi(2)).sum());
    if va == 0.0 || vb == 0.0 {
        0.0
    } else {
        cov / (va * vb).sqrt()
    }
}

impl Audit {
    /// A Markdown table per audited state, then the means and the reward error along the horizon.
    pub fn markdown(&self) -> String {
        let through = match self.generator {
            Generator::Truth => "the ground truth",
            Generator::Learned => "the learned model",
        };
        let acting = match self.actor {
            Actor::Proposal => "the proposal alone",
            Actor::Planner => "the job's planner",
            Actor::TruthPlanner => "the job's planner over the ground truth",
        };
        let mut s = format!("States of an episode of {acting}; H = {}, S = {} sequences of the proposal per state, chosen closed loop through {through}\n\n", self.horizon, self.samples);
        s += "| step | upright | episode reward to the next | rank corr. | true mean | predicted mean | model's pick: true | model's pick: predicted | true best |\n|---|---|---|---|---|---|---|---|---|\n";
        let row = |a: &StateAudit, name: String| {
            format!("| {name} | {:.2} | {:.2} | {:.2} | {:.3} | {:.3} | {:.3} | {:.3} | {:.3} |\n", a.upright, a.segment_return, a.rank_correlation, a.true_mean, a.predicted_mean, a.pick_true, a.pick_predicted, a.true_best)
        };
        for a in &self.states {
            s += &row(a, a.step.to_string());
        }
        let m = self.mean();
        s += &row(&m, "mean".into());
        s += "\n| horizon step | reward bias (predicted − true) | reward rms error |\n|---|---|---|\n";
        for t in 0..self.horizon {
            s += &format!("| {} | {:+.3} | {:.3} |\n", t + 1, m.reward_bias[t], m.reward_rms[t]);
        }
        match &self.open_loop {
            Some(e) => {
                s += &format!(
                    "\nOpen loop along the episode itself ({} windows of H steps, its own actions; mean squared error per number in units of its std over the episode; in brackets, holding still)\n\n| horizon step | learned | hold still |\n|---|---|---|\n",
                    e.windows
                );
                for (k, h) in e.horizons.iter().enumerate() {
                    s += &format!("| {h} | {:.3} | ({:.3}) |\n", e.learned[k], e.hold_still[k]);
                }
            }
            None => s += "\nOpen loop along the episode: no window of H steps (the episode is shorter, or reaches a target in every window)\n",
        }
        s
    }

    /// The mean over audited states of every number.
    pub fn mean(&self) -> StateAudit {
        let n = self.states.len().max(1) as f64;
        let avg = |f: &dyn Fn(&StateAudit) -> f64| self.states.iter().map(f).sum::<f64>() / n;
        let along = |f: &dyn Fn(&StateAudit) -> &Vec<f64>| (0..self.horizon).map(|t| self.states.iter().map(|a| f(a)[t]).sum::<f64>() / n).collect();
        StateAudit {
            step: 0,
            segment_return: avg(&|a| a.segment_return),
            upright: avg(&|a| a.upright),
            rank_correlation: avg(&|a| a.rank_correlation),
            true_mean: avg(&|a| a.true_mean),
            predicted_mean: avg(&|a| a.predicted_mean),
            pick_true: avg(&|a| a.pick_true),
            pick_predicted: avg(&|a| a.pick_predicted),
            true_best: avg(&|a| a.true_best),
            reward_bias: along(&|a| &a.reward_bias),
            reward_rms: along(&|a| &a.reward_rms),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::spearman;

    #[test]
    fn spearman_of_monotone_and_reversed_orders() {
        let a = [1.0, 2.0, 3.0, 4.0];
        assert!((spearman(&a, &[10.0, 20.0, 30.0, 40.0]) - 1.0).abs() < 1e-12);
        assert!((spearman(&a, &[4.0, 3.0, 2.0, 1.0]) + 1.0).abs() < 1e-12);
        assert_eq!(spearman(&a, &[1.0, 1.0, 1.0, 1.0]), 0.0);
    }
}
