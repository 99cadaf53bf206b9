//! What a plan costs before it runs (`mbrl run --dry-run`): per job, its
//! environment steps, learner steps and planner rollouts (control steps
//! through MuJoCo, or particle steps through a learned model), and a wall
//! time estimated from the rates `make bench` stored under `results/`. A
//! part with no measured rate is named, never guessed; the estimate is then
//! a lower bound and says so.

use std::path::Path;

use crate::bodies::BodyKind;
use crate::catalogue::{Jobs, Plan};
use crate::job::{EvalSpec, Job, Key, ModelKind, Params, TrainSpec};
use crate::learning::LearnerConfig;
use crate::tasks::TaskKind;
use crate::text::duration;
use crate::Error;

/// The rates `make bench` measured on one thread, as its CSV files hold them.
#[derive(Debug, Default)]
pub struct Rates {
    /// (body, what, physics steps/s): `mj_step (free run)`, `smc`, `cem`.
    physics: Vec<(String, String, f64)>,
    /// (body, task, hidden widths, particle steps/s) of the learned model.
    learned: Vec<(String, String, String, f64)>,
    /// (what, networks, batch, steps/s): `learner step` (networks `small` or
    /// `paper`), `model learner step (walking|gttp)` (networks its widths).
    learner: Vec<(String, String, usize, f64)>,
}

/// One CSV file of ours: its rows as (header → field).
fn read_rows(path: &Path) -> Vec<std::collections::HashMap<String, String>> {
    let Ok(text) = std::fs::read_to_string(path) else { return vec![] };
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap_or_default().split(',').collect();
    lines.map(|l| header.iter().map(|h| h.to_string()).zip(l.split(',').map(str::to_string)).collect()).collect()
}

fn number(row: &std::collections::HashMap<String, String>, key: &str) -> Option<f64> {
    row.get(key)?.parse().ok().filter(|v: &f64| v.is_finite() && *v > 0.0)
}

impl Rates {
    /// The one-thread rates in `results` (`bench.csv`, `bench_learner.csv`,
    /// `bench_learned_model.csv`); none where a file is missing.
    pub fn load(results: &Path) -> Self {
        let one_thread = |r: &std::collections::HashMap<String, String>| r.get("threads").map(String::as_str) == Some("1");
        let physics = read_rows(&results.join("bench.csv"))
            .into_iter()
            .filter(one_thread)
            .filter_map(|r| Some((r.get("body")?.clone(), r.get("what")?.clone(), number(&r, "physics_steps_per_s")?)))
            .collect();
        let learned = read_rows(&results.join("bench_learned_model.csv"))
            .into_iter()
            .filter(one_thread)
            .filter_map(|r| {
                let per_s = number(&r, "model_gflops")? * 1e9 / number(&r, "flops_per_particle_step")?;
                Some((r.get("body")?.clone(), r.get("task")?.clone(), r.get("hidden")?.clone(), per_s))
            })
            .collect();
        // The GPU's learner rows (`mbrl bench --device cuda`) sit beside the CPU's as `learner step (cuda)`.
        let gpu = read_rows(&results.join("bench_learner_cuda.csv")).into_iter().filter(|r| r.get("what").map(String::as_str) == Some("learner step (cuda)"));
        let learner = read_rows(&results.join("bench_learner.csv"))
            .into_iter()
            .chain(gpu)
            .filter(one_thread)
            .filter_map(|r| Some((r.get("what")?.clone(), r.get("networks")?.clone(), r.get("batch")?.parse().ok()?, number(&r, "steps_per_s")?)))
            .collect();
        Self { physics, learned, learner }
    }

    fn physics(&self, body: BodyKind, what: &str) -> Option<f64> {
        self.physics.iter().find(|(b, w, _)| b == body.name() && w == what).map(|r| r.2)
    }

    /// The learned model's particle steps/s; a walking task costs what forward walking does.
    fn learned(&self, body: BodyKind, task: TaskKind, hidden: &[usize]) -> Option<f64> {
        let (widths, task) = (widths(hidden), if task == TaskKind::Gttp { "gttp" } else { "walk_forward" });
        self.learned.iter().find(|(b, t, h, _)| b == body.name() && t == task && *h == widths).map(|r| r.3)
    }

    fn learner(&self, config: &LearnerConfig) -> Option<f64> {
        self.step_rate("learner step", networks_name(config)?, config.batch)
    }

    /// The learner's steps/s on a GPU, where `mbrl bench --device cuda` measured it.
    fn gpu_learner(&self, config: &LearnerConfig) -> Option<f64> {
        self.step_rate("learner step (cuda)", networks_name(config)?, config.batch)
    }

    /// The model learner's steps/s (the bench's are the Ant's).
    fn model_learner(&self, task: TaskKind, hidden: &[usize], batch: usize) -> Option<f64> {
        let what = if task == TaskKind::Gttp { "model learner step (gttp)" } else { "model learner step (walking)" };
        self.step_rate(what, &widths(hidden), batch)
    }

    fn step_rate(&self, what: &str, networks: &str, batch: usize) -> Option<f64> {
        self.learner.iter().find(|(w, n, b, _)| w == what && n == networks && *b == batch).map(|r| r.3)
    }
}

/// `256-256`.
fn widths(hidden: &[usize]) -> String {
    let w: Vec<String> = hidden.iter().map(usize::to_string).collect();
    w.join("-")
}

/// The bench's name for a learner's layer sizes: `small` (128-128 everywhere) or `paper` (acme's defaults).
fn networks_name(c: &LearnerConfig) -> Option<&'static str> {
    let small = LearnerConfig::small_networks();
    let paper = LearnerConfig::default();
    let same = |a: &LearnerConfig| a.policy_hidden == c.policy_hidden && a.critic_hidden == c.critic_hidden && a.proposal_hidden == c.proposal_hidden && a.action_samples == c.action_samples;
    if same(&small) {
        Some("small")
    } else if same(&paper) {
        Some("paper")
    } else {
        None
    }
}

/// What one job costs.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct JobCost {
    pub label: String,
    /// Environment steps, the evaluation episodes' included.
    pub env_steps: u64,
    pub learner_steps: u64,
    /// Planner control steps through MuJoCo (each `substeps` physics steps).
    pub physics_steps: u64,
    /// Planner particle steps through a learned model.
    pub model_steps: u64,
    /// Estimated seconds on one thread, of the parts with a measured rate.
    pub seconds: f64,
    /// The parts with no measured rate (the estimate leaves them out).
    pub unmeasured: Vec<String>,
    /// Of `seconds`, the learner's steps on the CPU; and the same steps on
    /// a GPU, where its rate was measured.
    pub learner_seconds: f64,
    pub gpu_learner_seconds: Option<f64>,
}

impl JobCost {
    /// Adds `count` units at `rate` per second, or names the part unmeasured.
    fn add(&mut self, count: f64, rate: Option<f64>, part: impl FnOnce() -> String) {
        if count <= 0.0 {
            return;
        }
        match rate {
            Some(r) => self.seconds += count / r,
            None => self.unmeasured.push(part()),
        }
    }
}

/// Every job's cost in `plan`, from `rates`.
pub fn plan_cost(plan: &Plan, rates: &Rates) -> Result<Vec<JobCost>, Error> {
    let mut substeps = std::collections::HashMap::new();
    let mut substeps_of = |body: BodyKind| -> Result<f64, Error> {
        if let Some(&s) = substeps.get(&body) {
            return Ok(s);
        }
        let s = body.load()?.substeps() as f64;
        substeps.insert(body, s);
        Ok(s)
    };
    match &plan.jobs {
        Jobs::Evaluation(jobs) => jobs.iter().map(|j| Ok(evaluation_cost(j, substeps_of(j.body)?, rates))).collect(),
        Jobs::Training(jobs) => jobs.iter().map(|j| Ok(training_cost(j, substeps_of(j.body)?, rates))).collect(),
    }
}

/// The model steps per action of a planner, as it declares them (S × H,
/// × I where it iterates), and its bench name.
fn rollouts_per_action(params: &Params) -> Option<(u64, &'static str)> {
    Some((params.planner.model_steps(&params.settings)?, params.planner.name()))
}

/// `row / column SMC S=100 H=10 [id]` (and `I=` for a planner that iterates).
fn evaluation_label(job: &EvalSpec) -> String {
    let s = &job.params.settings;
    let planner = match job.params.planner.info() {
        None => String::new(),
        Some(p) => {
            let count = |k: Key| s.count(k).map_or("?".to_string(), |n| n.to_string());
            let iterations = s.count(Key::Iterations).map_or(String::new(), |i| format!(" I={i}"));
            format!(" {} S={} H={}{iterations}", p.label, count(Key::Samples), count(Key::Horizon))
        }
    };
    format!("{} / {}{planner} [{}]", job.row, job.column, job.id())
}

fn evaluation_cost(job: &EvalSpec, substeps: f64, rates: &Rates) -> JobCost {
    let env_steps = (job.episodes * job.episode_length) as u64;
    let mut cost = JobCost { label: evaluation_label(job), env_steps, ..JobCost::default() };
    cost.add(env_steps as f64 * substeps, rates.physics(job.body, "mj_step (free run)"), || format!("mj_step on the {}", job.body.name()));
    let Some((per_action, planner)) = rollouts_per_action(&job.params) else { return cost };
    let steps = env_steps * per_action;
    match job.model {
        ModelKind::GroundTruth => {
            cost.physics_steps = steps;
            cost.add(steps as f64 * substeps, rates.physics(job.body, planner), || format!("{planner} on the {}", job.body.name()));
        }
        ModelKind::Pretrained | ModelKind::Aggregated => {
            cost.model_steps = steps;
            let hidden = learned_widths(job);
            let rate = hidden.as_ref().and_then(|h| rates.learned(job.body, job.task, h));
            cost.add(steps as f64, rate, || format!("the learned model of {} ({})", job.column, hidden.map_or("no model.json".into(), |h| format!("{h:?}"))));
        }
        ModelKind::None => {}
    }
    cost
}

/// The hidden widths of the learned model `job` plans with, from its `model.json`.
fn learned_widths(job: &EvalSpec) -> Option<Vec<usize>> {
    #[derive(serde::Deserialize)]
    struct Widths {
        hidden: Vec<usize>,
    }
    let dir = job.model.learned_dir(&job.column)?;
    crate::pretrained::read_manifest::<Widths>(&dir.join(crate::pretrained::MODEL_MANIFEST)).ok().map(|w| w.hidden)
}

fn training_cost(job: &TrainSpec, substeps: f64, rates: &Rates) -> JobCost {
    let (len, c) = (&job.length, &job.learner);
    let acting = len.env_steps;
    // The learner starts after the warm-up, then keeps its rate.
    let learning = acting.saturating_sub(c.min_replay_steps);
    let learner_steps = (learning as f64 / c.actor_steps_per_learner_step).round() as u64;
    let points = len.env_steps / len.eval_every + 1 + u64::from(len.env_steps % len.eval_every != 0);
    let eval_steps = points * (len.eval_episodes * len.episode_length) as u64;
    let mut cost = JobCost { label: job.label(), env_steps: acting + eval_steps, learner_steps, ..JobCost::default() };
    cost.add(cost.env_steps as f64 * substeps, rates.physics(job.body, "mj_step (free run)"), || format!("mj_step on the {}", job.body.name()));
    let rate = rates.learner(c);
    cost.learner_seconds = rate.map_or(0.0, |r| learner_steps as f64 / r);
    cost.gpu_learner_seconds = rates.gpu_learner(c).map(|r| learner_steps as f64 / r);
    cost.add(learner_steps as f64, rate, || {
        let nets = networks_name(c).map_or_else(|| format!("networks {:?}/{:?}", c.policy_hidden, c.critic_hidden), str::to_string);
        format!("the learner ({nets}, batch {})", c.batch)
    });
    if let Some(m) = &job.model {
        // Planning through the model, for a job that plans; its learner's
        // steps, for every job that learns one (in tandem or to plan with).
        if let Some(p) = &job.planning {
            let planned = (job.p_plan * learning as f64).round() as u64;
            // As the planner declares its cost (S × H for SMC, × I where it iterates).
            let per_action = p.planner_settings().ok().and_then(|(k, s)| k.model_steps(&s)).unwrap_or((p.samples * p.horizon) as u64);
            cost.model_steps = planned * per_action;
            let rate = rates.learned(job.body, job.task, &m.hidden);
            cost.add(cost.model_steps as f64, rate, || format!("the learned model ({:?})", m.hidden));
        }
        let model_rate = rates.model_learner(job.task, &m.hidden, m.batch);
        cost.add((learner_steps * m.ensemble.max(1) as u64) as f64, model_rate, || format!("the model learner ({:?}, batch {})", m.hidden, m.batch));
    }
    cost
}

/// An estimate as text: `≥ ` where parts had no rate, `not measured` where none had.
fn estimate(seconds: f64, partial: bool) -> String {
    match (seconds > 0.0, partial) {
        (false, true) => "not measured".into(),
        (true, true) => format!("≥ {}", duration(seconds)),
        _ => duration(seconds),
    }
}

/// The plan's wall time on `cores` cores: jobs one per core, as the runner
/// schedules them (never below the longest job).
pub fn wall_on(costs: &[JobCost], cores: usize) -> f64 {
    let total: f64 = costs.iter().map(|c| c.seconds).sum();
    let longest = costs.iter().map(|c| c.seconds).fold(0.0, f64::max);
    (total / cores.max(1) as f64).max(longest)
}

/// The per-job table and the totals, on this machine's `cores` and on a 16-core node.
pub fn markdown(costs: &[JobCost], cores: usize) -> String {
    let mut out = String::from("| job | env steps | learner steps | planner physics steps | planner model steps | est. time (1 thread) |\n|---|---|---|---|---|---|\n");
    for c in costs {
        out += &format!("| {} | {} | {} | {} | {} | {} |\n", c.label, c.env_steps, c.learner_steps, c.physics_steps, c.model_steps, estimate(c.seconds, !c.unmeasured.is_empty()));
    }
    let sum = |f: fn(&JobCost) -> u64| costs.iter().map(f).sum::<u64>();
    out += &format!(
        "\n{} jobs: {} env steps, {} learner steps, {} planner physics steps, {} planner model steps.\n",
        costs.len(),
        sum(|c| c.env_steps),
        sum(|c| c.learner_steps),
        sum(|c| c.physics_steps),
        sum(|c| c.model_steps)
    );
    let mut missing: Vec<&String> = costs.iter().flat_map(|c| &c.unmeasured).collect();
    missing.sort();
    missing.dedup();
    let partial = !missing.is_empty();
    out += &format!(
        "Estimated wall time: {} on this machine ({cores} cores), {} on a 16-core node (jobs one per core).\n",
        estimate(wall_on(costs, cores), partial),
        estimate(wall_on(costs, 16), partial)
    );
    if missing.is_empty() {
        out += "Every part has a rate from `make bench` (results/bench*.csv), measured on one thread of this machine.\n";
    } else {
        let names: Vec<&str> = missing.iter().map(|s| s.as_str()).collect();
        out += &format!("No rate measured for: {} (left out of the estimate; `make bench` measures the planners, the learned model and the learner).\n", names.join("; "));
    }
    out += &match wall_with_gpu(costs, 16) {
        Some(s) => format!("On a 16-core + 1-GPU node (the learners on the GPU one at a time, the rest one job per core): {}.\n", estimate(s, partial)),
        None => "No GPU learner rate is stored (`mbrl bench --device cuda`, run by scripts/gpu-check.sh, measures it): the estimates are the CPU's.\n".into(),
    };
    out
}

/// The plan's wall time on `cores` cores and one GPU that takes every job's
/// learner steps in turn; `None` unless every job that learns has a GPU rate.
pub fn wall_with_gpu(costs: &[JobCost], cores: usize) -> Option<f64> {
    let learning: Vec<&JobCost> = costs.iter().filter(|c| c.learner_seconds > 0.0).collect();
    if learning.is_empty() || learning.iter().any(|c| c.gpu_learner_seconds.is_none()) {
        return None;
    }
    let gpu: f64 = learning.iter().filter_map(|c| c.gpu_learner_seconds).sum();
    let cpu: Vec<JobCost> = costs.iter().map(|c| JobCost { seconds: c.seconds - c.learner_seconds, ..c.clone() }).collect();
    let longest = costs.iter().map(|c| c.seconds - c.learner_seconds + c.gpu_learner_seconds.unwrap_or(0.0)).fold(0.0, f64::max);
    Some(wall_on(&cpu, cores).max(gpu).max(longest))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn job(seconds: f64, learner: f64, gpu: Option<f64>) -> JobCost {
        JobCost { seconds, learner_seconds: learner, gpu_learner_seconds: gpu, ..JobCost::default() }
    }

    #[test]
    fn a_gpu_takes_the_learners_in_turn_and_the_cores_the_rest() {
        // Four jobs of 100 s, 80 of them learning; the GPU learns 10 times as fast.
        let costs = vec![job(100.0, 80.0, Some(8.0)); 4];
        // On 16 cores: the CPU parts (20 s each) run side by side, the GPU's 4 × 8 s in turn.
        assert_eq!(wall_with_gpu(&costs, 16), Some(32.0));
        // One core: the 4 × 20 s of CPU work.
        assert_eq!(wall_with_gpu(&costs, 1), Some(80.0));
        // A job without a GPU rate: no GPU estimate at all.
        let mut partial = costs.clone();
        partial[0].gpu_learner_seconds = None;
        assert_eq!(wall_with_gpu(&partial, 16), None);
        assert_eq!(wall_with_gpu(&[job(50.0, 0.0, None)], 16), None);
    }
}
