//! `mbrl render`: one episode of an agent as a clip. The agent is a table
//! or figure job (a row on a column: its proposal alone, or MPC over the
//! simulator or the learned model), or a training checkpoint's policy
//! acting with its mean action. Frames come from MuJoCo's offscreen
//! renderer on a headless EGL context (`egl`), through a camera that tracks
//! the body and marks the task's goal (`camera`), with the time, the return
//! so far, the agent and the task drawn over them (`overlay`), and go to MP4
//! or GIF (`encode`).
//!
//! The episode is the one the runner plays for that job and index (the same
//! initial state and the agent's same random stream), cut to `seconds`.

pub mod camera;
pub mod egl;
pub mod encode;
pub mod overlay;

use std::path::Path;

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

pub use camera::{Camera, Frame, Marker};
pub use overlay::Caption;

use crate::env::Env;
use crate::evaluation_agent::EvaluationAgent;
use crate::job::{EvalSpec, TrainSpec};
use crate::learning::checkpoint;
use crate::nets::GaussianNet;
use crate::results::Store;
use crate::runner::train::{checkpoint_dir, Seeds};
use crate::runner::{agent_seed, episode_seed};
use crate::tasks::Goal;
use crate::Error;

/// Who acts in the rendered episode.
pub enum Agent<'a> {
    /// A table or figure job's agent.
    Job(&'a EvalSpec),
    /// A training job's policy from its checkpoint in `store` (its mean action).
    Checkpoint { job: &'a TrainSpec, store: &'a Store },
}

/// What to render.
#[derive(Clone, Debug)]
pub struct RenderOptions {
    /// The job's episode index (its initial state and random stream).
    pub episode: usize,
    /// Simulated seconds to render (the whole episode when none).
    pub seconds: Option<f64>,
    pub width: usize,
    pub height: usize,
    /// Frames per simulated second (a frame every so many control steps).
    pub fps: u32,
    /// The agent and task the overlay names; none draws no overlay.
    pub caption: Option<Caption>,
}

/// A rendered episode.
pub struct Clip {
    pub frames: Vec<Frame>,
    pub fps: u32,
    pub steps: usize,
    pub ret: f64,
    /// The check, measured on the scene's frames before the overlay is
    /// drawn on them (its box and running text would pass a blank or
    /// frozen scene).
    pub check: ClipCheck,
}

/// The acting side of an episode: the job's agent, or a checkpoint's policy.
enum Actor {
    Planner(Box<EvaluationAgent>, ChaCha8Rng),
    Policy(GaussianNet, ChaCha8Rng),
}

impl Actor {
    fn act(&mut self, env: &Env, action: &mut [f64]) -> Result<(), Error> {
        match self {
            Actor::Planner(agent, rng) => {
                agent.act(env, rng, action);
            }
            Actor::Policy(net, rng) => {
                net.act(env.obs(), env.layout().len(), rng, true, action, None).map_err(|e| Error::Render(format!("policy: {e}")))?;
            }
        }
        Ok(())
    }
}

/// The environment, the actor and the episode's initial-state seed of `agent`.
fn set_up(agent: &Agent, episode: usize) -> Result<(Env, Actor, u64), Error> {
    match agent {
        Agent::Job(job) => {
            let body = job.body.load_in(job.world.as_ref())?;
            let env = Env::new(body.clone(), job.task.make(body.as_ref())?);
            let actor = Actor::Planner(Box::new(EvaluationAgent::for_job(job, &env)?), ChaCha8Rng::seed_from_u64(agent_seed(job, episode)));
            Ok((env, actor, episode_seed(job, episode)))
        }
        Agent::Checkpoint { job, store } => {
            let dir = checkpoint_dir(store, job);
            let (tensors, _) = checkpoint::load::<serde_json::Value>(&dir)?
                .ok_or_else(|| Error::Render(format!("{}: no checkpoint (fix: `mbrl run` the job first; `mbrl status` shows what is stored)", dir.display())))?;
            let body = job.body.load_in(job.world.as_ref())?;
            let env = Env::new(body.clone(), job.task.make(body.as_ref())?);
            let net = GaussianNet::saved(env.layout().len(), &job.learner.policy_hidden, body.action_len(), "policy", &tensors).map_err(|e| Error::Render(format!("{}: {e}", dir.display())))?;
            let seeds = Seeds::of(job);
            Ok((env, Actor::Policy(net, ChaCha8Rng::seed_from_u64(seeds.learner)), seeds.eval_episode(episode as u64)))
        }
    }
}

/// Plays the episode and renders it.
pub fn render(agent: &Agent, opts: &RenderOptions) -> Result<Clip, Error> {
    let (mut env, mut actor, seed) = set_up(agent, opts.episode)?;
    let length = match agent {
        Agent::Job(j) => j.episode_length,
        Agent::Checkpoint { job, .. } => job.length.episode_length,
    };
    let dt = env.body().control_dt();
    let steps = opts.seconds.map_or(length, |s| ((s / dt).round() as usize).clamp(1, length));
    let every = ((1.0 / (opts.fps.max(1) as f64 * dt)).round() as usize).max(1);
    let mut camera = Camera::new(env.body().as_ref(), opts.width, opts.height)?;
    env.reset(seed);
    let mut action = vec![0.0; env.body().action_len()];
    let (mut frames, mut ret, mut done) = (vec![], 0.0, 0);
    let mut scene = SceneCheck::default();
    let mut shoot = |env: &Env, done: usize, ret: f64| -> Result<Frame, Error> {
        let mut frame = camera.frame(env.data(), marker(env.goal()))?;
        scene.add(&frame);
        if let Some(caption) = &opts.caption {
            overlay::draw(&mut frame, caption, done as f64 * dt, ret)?;
        }
        Ok(frame)
    };
    frames.push(shoot(&env, 0, 0.0)?);
    while done < steps {
        actor.act(&env, &mut action)?;
        let step = env.step(&action);
        ret += step.reward;
        done += 1;
        if done % every == 0 {
            frames.push(shoot(&env, done, ret)?);
        }
        if step.terminated {
            break;
        }
    }
    let check = scene.check();
    Ok(Clip { frames, fps: (1.0 / (every as f64 * dt)).round() as u32, steps: done, ret, check })
}

/// The clip check's measures, gathered frame by frame: the least
/// brightness spread, and the first and the latest frame.
#[derive(Default)]
struct SceneCheck {
    least_spread: Option<f64>,
    first: Option<Frame>,
    last: Option<Frame>,
}

impl SceneCheck {
    fn add(&mut self, frame: &Frame) {
        let spread = encode::brightness_spread(frame);
        self.least_spread = Some(self.least_spread.map_or(spread, |s| s.min(spread)));
        match self.first {
            None => self.first = Some(frame.clone()),
            Some(_) => self.last = Some(frame.clone()),
        }
    }

    fn check(&self) -> ClipCheck {
        let first_to_last = match (&self.first, self.last.as_ref().or(self.first.as_ref())) {
            (Some(a), Some(b)) => encode::difference(a, b),
            _ => 0.0,
        };
        ClipCheck { least_spread: self.least_spread.unwrap_or(0.0), first_to_last }
    }
}

/// What the scene shows of `goal`: the target pose's ghost, the walking direction's arrow.
pub fn marker(goal: &Goal) -> Marker<'_> {
    match goal {
        Goal::Pose(t) => Marker::Pose(&t.qpos),
        Goal::Direction(d) => Marker::Direction(*d),
        Goal::None => Marker::None,
    }
}

/// What the clip check measures: the least brightness spread of any frame
/// (a blank frame has none), and how far the last frame is from the first.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ClipCheck {
    pub least_spread: f64,
    pub first_to_last: f64,
}

impl ClipCheck {
    /// Whether every frame shows something and the picture moves.
    pub fn passes(&self) -> bool {
        self.least_spread > 5.0 && self.first_to_last > 0.5
    }
}

/// The clip's check, measured on its scene before the overlay.
pub fn check(clip: &Clip) -> ClipCheck {
    clip.check
}

/// Writes the clip to `path` (MP4 or GIF by its extension).
pub fn save(clip: &Clip, path: &Path) -> Result<(), Error> {
    encode::write(&clip.frames, clip.fps, path)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A blank, frozen scene fails the check even with the overlay's box
    /// and running text drawn on it, which alone would pass a check of the
    /// drawn frames.
    #[test]
    fn the_check_measures_the_scene_not_the_overlay() {
        let blank = Frame { width: 200, height: 120, rgb: vec![128; 200 * 120 * 3] };
        let caption = Caption { agent: "agent".into(), task: "task".into() };
        let mut scene = SceneCheck::default();
        let mut drawn = SceneCheck::default();
        for k in 0..3 {
            scene.add(&blank);
            let mut frame = blank.clone();
            overlay::draw(&mut frame, &caption, k as f64, 10.0 * k as f64).unwrap();
            drawn.add(&frame);
        }
        assert!(drawn.check().passes(), "the overlay alone no longer passes a check of the drawn frames: the test shows nothing");
        assert!(!scene.check().passes(), "a blank scene passed: {:?}", scene.check());
    }
}
