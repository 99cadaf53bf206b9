//! Learned-model planning speed: SMC at S = 250, H = 10 through the learned
//! model (walking and go-to-target-pose, both bodies), in planned actions per
//! second on 1 and 2 threads against the paper's 20 Hz actor budget, and the
//! model's floating-point rate as a fraction of this CPU's, measured on a
//! large f32 matrix product in the same run.

use std::time::Instant;

use candle_core::Tensor;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use super::{with_threads, ACTOR_HZ};
use crate::bodies::{Body, BodyKind};
use crate::env::Env;
use crate::models::learned::{DynamicsLayout, DynamicsNet, KinematicsNet, LearnedModel, Scales};
use crate::models::{Model, RootView};
use crate::nets::DEVICE;
use crate::planners::{Planner, PlanningParts, Smc, SmcConfig};
use crate::proposals::Gaussian;
use crate::tasks::TaskKind;
use crate::Error;

#[derive(Clone, Debug)]
pub struct LearnedModelRow {
    pub body: String,
    pub task: String,
    pub hidden: Vec<usize>,
    pub threads: usize,
    pub samples: usize,
    pub horizon: usize,
    pub actions_per_s: f64,
    /// Multiply-adds ×2 per model step of one particle (dynamics, and FK for GTTP).
    pub flops_per_particle_step: f64,
    pub model_gflops: f64,
    /// The same thread count's f32 matrix product rate.
    pub matmul_gflops: f64,
}

/// GFLOP/s of an n × n by n × n f32 product through candle (the best of a few).
fn matmul_gflops(n: usize, seconds: f64) -> Result<f64, candle_core::Error> {
    let a = Tensor::ones((n, n), candle_core::DType::F32, &DEVICE)?;
    let b = Tensor::ones((n, n), candle_core::DType::F32, &DEVICE)?;
    a.matmul(&b)?;
    let (start, mut best) = (Instant::now(), 0.0f64);
    while start.elapsed().as_secs_f64() < seconds {
        let t = Instant::now();
        let c = a.matmul(&b)?;
        let _ = c.dims();
        best = best.max(2.0 * (n * n * n) as f64 / t.elapsed().as_secs_f64() / 1e9);
    }
    Ok(best)
}

/// Multiply-adds ×2 of one particle's model step.
fn model_flops(layout: &DynamicsLayout, hidden: &[usize], body: &dyn Body, gttp: bool) -> f64 {
    let groups = layout.groups.len();
    let widest = layout.groups.iter().map(|g| g.len()).max().unwrap_or(0);
    let mut macs = (layout.proprio_len + layout.action_len) * groups * hidden[0];
    for w in hidden.windows(2) {
        macs += groups * w[0] * w[1];
    }
    macs += groups * hidden[hidden.len() - 1] * widest;
    if gttp {
        // Two FK passes (before and after), each two MLPs.
        let (j, b) = (body.joint_qpos().len(), body.observed_bodies().len());
        let mlp = |out: usize| {
            let mut m = j * hidden[0];
            for w in hidden.windows(2) {
                m += w[0] * w[1];
            }
            m + hidden[hidden.len() - 1] * out
        };
        macs += 2 * (mlp(3 * b) + mlp(4 * b));
    }
    2.0 * macs as f64
}

pub fn run(quick: bool, hidden: &[usize]) -> Result<Vec<LearnedModelRow>, Error> {
    let nn = |e: candle_core::Error| Error::Job(format!("learned-model bench: {e}"));
    let (samples, horizon, plans) = if quick { (16, 3, 2) } else { (250, 10, 40) };
    let mut rows = vec![];
    for kind in [BodyKind::Ant, BodyKind::Op3] {
        let body = kind.load()?;
        for task_kind in [TaskKind::WalkForward, TaskKind::Gttp] {
            let task = task_kind.make(body.as_ref())?;
            let mut env = Env::new(body.clone(), task.clone());
            env.reset(0);
            let layout = DynamicsLayout::of(body.as_ref());
            let mut rng = ChaCha8Rng::seed_from_u64(0);
            // Random weights: the speed does not depend on their values.
            let dynamics = DynamicsNet::new(layout.clone(), hidden, Scales::unit(layout.proprio_len), &mut rng).map_err(nn)?;
            let gttp = task_kind == TaskKind::Gttp;
            let kinematics = gttp
                .then(|| KinematicsNet::new(body.joint_qpos().len(), body.observed_bodies().len(), hidden, &mut rng))
                .transpose()
                .map_err(nn)?;
            let mut model = LearnedModel::new(dynamics, kinematics, body.as_ref(), env.layout()).map_err(|e| Error::Job(e.to_string()))?;
            let proposal = Gaussian::new(1.0, &body.action_range());
            let reward = task.planner_reward();
            let mut smc = Smc::new(SmcConfig { horizon, samples, temperature: 0.1 });
            let flops = model_flops(&layout, hidden, body.as_ref(), gttp);
            for threads in [1, 2] {
                let matmul = with_threads(threads, || matmul_gflops(1024, if quick { 0.05 } else { 0.5 })).map_err(nn)?;
                let (mut root, mut physics) = (vec![], vec![]);
                let obs = env.obs().to_vec();
                let wall = with_threads(threads, || {
                    let mut plan = |model: &mut LearnedModel, rng: &mut ChaCha8Rng| {
                        model.root_state(&RootView::of_env(&env, &mut physics), &mut root);
                        let parts = PlanningParts { model, proposal: &proposal, reward: reward.as_ref(), value: None };
                        smc.plan(parts, &root, &obs, rng);
                    };
                    plan(&mut model, &mut rng);
                    let start = Instant::now();
                    for _ in 0..plans {
                        plan(&mut model, &mut rng);
                    }
                    start.elapsed().as_secs_f64()
                });
                let actions_per_s = plans as f64 / wall;
                let model_gflops = actions_per_s * (samples * horizon) as f64 * flops / 1e9;
                rows.push(LearnedModelRow {
                    body: kind.name().into(),
                    task: task_kind.name().into(),
                    hidden: hidden.to_vec(),
                    threads,
                    samples,
                    horizon,
                    actions_per_s,
                    flops_per_particle_step: flops,
                    model_gflops,
                    matmul_gflops: matmul,
                });
            }
        }
    }
    Ok(rows)
}

pub fn csv(rows: &[LearnedModelRow]) -> String {
    let mut s = String::from("body,task,hidden,threads,actions_per_s,flops_per_particle_step,model_gflops,matmul_gflops\n");
    for r in rows {
        let hidden: Vec<String> = r.hidden.iter().map(|h| h.to_string()).collect();
        s += &format!(
            "{},{},{},{},{:.2},{:.0},{:.2},{:.2}\n",
            r.body,
            r.task,
            hidden.join("-"),
            r.threads,
            r.actions_per_s,
            r.flops_per_particle_step,
            r.model_gflops,
            r.matmul_gflops
        );
    }
    s
}

pub fn markdown(rows: &[LearnedModelRow]) -> String {
    let (s0, h0) = rows.first().map_or((0, 0), |r| (r.samples, r.horizon));
    let mut s = format!(
        "| body | task | group MLP widths | threads | actions/s (SMC, S = {s0}, H = {h0}) | vs 20 Hz | model GFLOP/s | f32 matmul GFLOP/s | model's share |\n|---|---|---|---|---|---|---|---|---|\n"
    );
    for r in rows {
        let hidden: Vec<String> = r.hidden.iter().map(|h| h.to_string()).collect();
        s += &format!(
            "| {} | {} | {} | {} | {:.1} | {:.2} | {:.1} | {:.1} | {:.0} % |\n",
            r.body,
            r.task,
            hidden.join("-"),
            r.threads,
            r.actions_per_s,
            r.actions_per_s / ACTOR_HZ,
            r.model_gflops,
            r.matmul_gflops,
            100.0 * r.model_gflops / r.matmul_gflops
        );
    }
    s
}
