//! How far a go-to-target-pose episode's first target is, and how close an
//! agent comes to reaching it.
//!
//! An agent learns the sparse bonus only if its exploring actions reach a
//! target now and then. The probe replays a row's episodes (the job's own
//! seeds, so at the task's own first phase it is the job's episodes) with
//! the first target drawn at a chosen curriculum phase, and reports per
//! episode the first target's distance and turn, the best dense reward
//! `r_dense` (eq. 7) on it, how many steps it spent over the threshold, and
//! whether and when it was reached (the threshold held for `N` steps).

use std::sync::Arc;

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use crate::env::Env;
use crate::evaluation_agent::EvaluationAgent;
use crate::geometry::{heading, wrap_angle};
use crate::job::{EvalSpec, TaskKind};
use crate::runner::{agent_seed, episode_seed};
use crate::tasks::gttp::Gttp;
use crate::tasks::Goal;
use crate::Error;

/// Who acts in the probed episodes.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum ProbeActor {
    /// The row's own agent (its proposal, or its planner).
    Row,
    /// Zero actions: the body left to stand where it dropped.
    Still,
}

/// One probed episode.
#[derive(Clone, Debug, PartialEq)]
pub struct FirstTarget {
    pub episode: usize,
    /// From the agent's root to the target's at the episode's start, in the plane (m).
    pub distance: f64,
    /// The target's heading less the agent's (degrees).
    pub turn_deg: f64,
    /// The best `r_dense` on the first target, before it was reached (NaN in an episode of no steps).
    pub best_dense: f64,
    /// Steps with `r_dense` over the threshold on the first target.
    pub steps_over: usize,
    /// The step at which the first target was reached.
    pub reached_at: Option<usize>,
    /// Targets reached over the episode.
    pub targets: usize,
    pub ret: f64,
    pub length: usize,
}

/// The probe of `episodes` episodes of `job` with the first target at
/// curriculum phase `first_phase`. Its episode k has the seeds of the job's
/// episode k, also past the job's own count. The row's agent is built for
/// `ProbeActor::Still` too (a pre-trained row needs its assets).
pub fn probe(job: &EvalSpec, first_phase: usize, episodes: usize, actor: ProbeActor) -> Result<Vec<FirstTarget>, Error> {
    if job.task != TaskKind::Gttp {
        return Err(Error::Job(format!("the target probe needs a go-to-target-pose column; `{}` is {} (fix: --column ant_gttp or op3_gttp)", job.column, job.task.name())));
    }
    let body = job.body.load_in(job.world.as_ref())?;
    let task = Gttp::new(body.as_ref())?.with_first_phase(first_phase);
    let (threshold, bonus) = (task.params().threshold, task.params().bonus);
    let mut env = Env::new(body.clone(), Arc::new(task));
    let mut agent = EvaluationAgent::for_job(job, &env)?;
    let mut action = vec![0.0; body.action_len()];
    let mut out = Vec::with_capacity(episodes);
    for k in 0..episodes {
        env.reset(episode_seed(job, k));
        agent.reset();
        let mut rng = ChaCha8Rng::seed_from_u64(agent_seed(job, k));
        let Goal::Pose(target) = env.goal().clone() else { unreachable!("a go-to-target-pose goal is a pose") };
        let q = env.data().qpos();
        let (dx, dy) = (target.root_pos[0] - q[0], target.root_pos[1] - q[1]);
        let turn = wrap_angle(heading(&target.root_quat) - heading(&q[3..7]));
        let mut row = FirstTarget {
            episode: k,
            distance: dx.hypot(dy),
            turn_deg: turn.to_degrees(),
            best_dense: f64::NEG_INFINITY,
            steps_over: 0,
            reached_at: None,
            targets: 0,
            ret: 0.0,
            length: 0,
        };
        while row.length < job.episode_length {
            match actor {
                ProbeActor::Row => _ = agent.act(&env, &mut rng, &mut action),
                ProbeActor::Still => action.fill(0.0),
            }
            let step = env.step(&action);
            row.ret += step.reward;
            row.length += 1;
            if row.reached_at.is_none() {
                // Before the first target is reached, the reward is r_dense alone; on the step it is, r_dense + the bonus.
                let dense = if step.achieved { step.reward - bonus } else { step.reward };
                row.best_dense = row.best_dense.max(dense);
                row.steps_over += usize::from(dense > threshold);
                if step.achieved {
                    row.reached_at = Some(row.length);
                }
            }
            if step.terminated {
                break;
            }
        }
        if row.length == 0 {
            row.best_dense = f64::NAN;
        }
        row.targets = env.achieved();
        out.push(row);
    }
    Ok(out)
}

/// The probe as a Markdown table with its summary line.
pub fn markdown(rows: &[FirstTarget], first_phase: usize) -> String {
    let mut s = String::from("| episode | distance (m) | turn (°) | best r_dense | steps over threshold | first reached at | targets | return |\n|---|---|---|---|---|---|---|---|\n");
    for r in rows {
        let at = r.reached_at.map_or("–".to_string(), |t| t.to_string());
        s += &format!(
            "| {} | {:.2} | {:.0} | {:.3} | {} | {at} | {} | {:.1} |\n",
            r.episode, r.distance, r.turn_deg, r.best_dense, r.steps_over, r.targets, r.ret
        );
    }
    let n = rows.len().max(1) as f64;
    let reached = rows.iter().filter(|r| r.reached_at.is_some()).count();
    let mean = |f: fn(&FirstTarget) -> f64| rows.iter().map(f).sum::<f64>() / n;
    s += &format!(
        "\nfirst target at phase {first_phase}: distance {:.2} m on average, best r_dense {:.3}; reached in {reached} of {} episodes; {:.2} targets per episode; return {:.1}\n",
        mean(|r| r.distance),
        mean(|r| r.best_dense),
        rows.len(),
        mean(|r| r.targets as f64),
        mean(|r| r.ret),
    );
    s
}
