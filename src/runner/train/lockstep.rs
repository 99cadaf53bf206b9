//! N actors in lockstep beside the learner (`actors: N`, N > 1, or any N
//! where the learner is on a GPU and the actors act on the CPU). A round is
//! one step of every actor whose episode is still running: the actors step
//! in parallel on the pool, with their own copy of the weights, while the
//! learner takes the steps the rate limiter owes it on the live weights.
//! After the round the actors' transitions go into replay in actor order and
//! their weights are copied from the learner's. So the actors always act one
//! round behind the learner (a fixed staleness, as an actor polling a
//! parameter server would be, but the same on every thread count), and a
//! seed gives one curve however many threads the pool has.
//!
//! Episodes run in groups of N that start together; an actor whose episode
//! ends early waits for the group. Checkpoints fall between groups, where no
//! episode is open, so a checkpoint holds the same things as a one-actor run's
//! plus each actor's random stream.

use std::collections::HashMap;

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;

use super::{act, learner_error, TrainingRun};
use crate::env::Env;
use crate::learning::replay::Batch;
use crate::learning::rng_state::RngState;
use crate::learning::{Learner, ModelLearner, PlanningActor, SequenceShape, SequenceWriter, Transition};
use crate::proposals::mixture::Mixture;
use crate::Error;

/// The actors and the weights they act with.
pub(super) struct Team {
    /// The actors' copy of the policy and the critic.
    weights: Learner,
    /// The actors' copy of the learned model, once the run has one.
    model: Option<ModelLearner>,
    actors: Vec<Actor>,
}

/// One actor: its environment, random stream, and open episode.
struct Actor {
    env: Env,
    rng: ChaCha8Rng,
    /// The policy of the team's weights (or the transfer mixture over it).
    behaviour: Mixture,
    planner: Option<PlanningActor>,
    obs: Vec<f64>,
    action: Vec<f64>,
    shape: SequenceShape,
    writer: SequenceWriter,
    ret: f64,
    steps: usize,
    done: bool,
}

/// What one actor step left for replay and the sums, applied after the round.
struct Stepped {
    sequences: Vec<Batch>,
    planned: bool,
    diverged: bool,
    /// The episode's return and targets reached, when this step ended it.
    ended: Option<(f64, f64)>,
}

/// Actor `i`'s own stream: apart from every other actor's and from the learner's.
fn actor_seed(base: u64, i: usize) -> u64 {
    base ^ (i as u64 + 1).wrapping_mul(0xd1b5_4a32_d192_ed03)
}

impl Team {
    /// A team for `run`: its actors' streams where its checkpoint left them,
    /// their weights the learner's.
    pub(super) fn new(run: &TrainingRun) -> Result<Self, Error> {
        let job = run.job;
        let weights = Learner::new(job.learner.clone(), run.dims, run.seeds.learner).map_err(learner_error)?;
        let mut actors = Vec::with_capacity(job.length.actors);
        for i in 0..job.length.actors {
            let env = Env::new(run.body.clone(), job.task.make(run.body.as_ref())?);
            let rng = match run.state.actor_rngs.get(i) {
                Some(saved) => saved.restore(),
                None => ChaCha8Rng::seed_from_u64(actor_seed(run.seeds.actor, i)),
            };
            let behaviour = match job.transfer.as_ref().filter(|t| t.anneal_steps.is_some()) {
                Some(t) => Mixture::with_reloaded(weights.policy.clone(), t.proposal(run.dims.proprio, run.dims.actions)?, run.dims.obs),
                None => Mixture::policy(weights.policy.clone(), run.dims.obs),
            };
            let writer = SequenceWriter::new(run.shape);
            let action = vec![0.0; run.dims.actions];
            actors.push(Actor { env, rng, behaviour, planner: None, obs: vec![], action, shape: run.shape, writer, ret: 0.0, steps: 0, done: true });
        }
        let mut team = Self { weights, model: None, actors };
        team.refresh(run)?;
        Ok(team)
    }

    /// The actors' copy of the learner (on the CPU).
    pub(super) fn weights(&self) -> &Learner {
        &self.weights
    }

    /// Copies the learner's weights to the actors; gives them planners over
    /// a copy of the learned model once the run has made one.
    fn refresh(&mut self, run: &TrainingRun) -> Result<(), Error> {
        self.weights.copy_acting_weights_from(&run.learner).map_err(learner_error)?;
        let (Some(live), Some(planning)) = (run.model.as_ref(), run.planning) else { return Ok(()) };
        match &self.model {
            Some(copy) => copy.copy_weights_from(live).map_err(learner_error)?,
            None => {
                let mut tensors = HashMap::new();
                live.save_into("model", &mut tensors).map_err(learner_error)?;
                let copy = ModelLearner::load(&run.body, run.with_kinematics, &run.model_config, "model", &tensors).map_err(learner_error)?;
                for a in &mut self.actors {
                    a.planner = Some(PlanningActor::new(planning, &self.weights, &copy, &a.env, &a.behaviour)?);
                }
                self.model = Some(copy);
            }
        }
        Ok(())
    }
}

impl Actor {
    fn start(&mut self, seed: u64) {
        self.obs = self.env.reset(seed).to_vec();
        if let Some(p) = self.planner.as_mut() {
            p.reset();
        }
        self.writer = SequenceWriter::new(self.shape);
        (self.ret, self.steps, self.done) = (0.0, 0, false);
    }

    /// One step of Alg. 1's actor, as the one-actor run takes it.
    fn step(&mut self, p_plan: f64, mixture_weight: Option<f64>, episode_length: usize) -> candle_core::Result<Stepped> {
        if let Some(w) = mixture_weight {
            self.behaviour.set_weight(w);
            if let Some(p) = self.planner.as_mut() {
                p.set_mixture_weight(w);
            }
        }
        let mut log_prob = 0.0;
        let planned = act(self.planner.as_mut(), p_plan, &self.behaviour, &self.env, &mut self.rng, &mut self.action, &mut log_prob)?;
        let step = self.env.step(&self.action);
        if !step.reward.is_finite() || !self.env.obs().iter().all(|v| v.is_finite()) {
            self.done = true;
            return Ok(Stepped { sequences: vec![], planned, diverged: true, ended: None });
        }
        let tr = Transition { obs: &self.obs, action: &self.action, behaviour_log_prob: log_prob, reward: step.reward, terminal: step.terminated, next_obs: self.env.obs() };
        let mut sequences: Vec<Batch> = self.writer.push(&tr).into_iter().collect();
        self.ret += step.reward;
        self.steps += 1;
        self.obs.clear();
        self.obs.extend_from_slice(self.env.obs());
        let mut ended = None;
        if step.terminated || self.steps == episode_length {
            sequences.extend(self.writer.finish());
            self.done = true;
            ended = Some((self.ret, self.env.achieved() as f64));
        }
        Ok(Stepped { sequences, planned, diverged: false, ended })
    }
}

impl TrainingRun<'_> {
    /// One group of N episodes, the actors in lockstep beside the learner.
    pub(super) fn lockstep_episodes(&mut self) -> Result<(), Error> {
        let mut team = match self.team.take() {
            Some(team) => team,
            None => Team::new(self)?,
        };
        let outcome = self.lockstep_group(&mut team);
        self.state.actor_rngs = team.actors.iter().map(|a| RngState::of(&a.rng)).collect();
        self.team = Some(team);
        outcome
    }

    fn lockstep_group(&mut self, team: &mut Team) -> Result<(), Error> {
        let first = self.state.episodes;
        for (i, a) in team.actors.iter_mut().enumerate() {
            a.start(self.seeds.episode(first + i as u64));
        }
        let episode_length = self.job.length.episode_length;
        loop {
            let active = team.actors.iter().filter(|a| !a.done).count();
            if active == 0 {
                break;
            }
            // The learner steps a one-actor run would take before these inserts.
            let mut learner_steps = 0;
            for _ in 0..active {
                // The learner waits while replay holds nothing to sample.
                while !self.state.limiter.can_insert() && !self.replay.is_empty() {
                    learner_steps += 1;
                    self.state.limiter.sample();
                }
                self.state.limiter.insert();
            }
            let weight = self.job.transfer.as_ref().map(|t| t.mixture_weight(self.learner.steps()));
            let (p_plan, actors) = (self.job.p_plan, &mut team.actors);
            let (stepped, learned) = rayon::join(
                || actors.par_iter_mut().filter(|a| !a.done).map(|a| a.step(p_plan, weight, episode_length)).collect::<Vec<_>>(),
                || (0..learner_steps).try_for_each(|_| self.learner_step()),
            );
            learned?;
            for s in stepped {
                self.take(s.map_err(learner_error)?)?;
            }
            team.refresh(self)?;
        }
        self.state.episodes = first + team.actors.len() as u64;
        Ok(())
    }

    /// Replay and the sums take one actor step.
    fn take(&mut self, s: Stepped) -> Result<(), Error> {
        if s.diverged {
            return Err(Error::Job(format!("simulation diverged at env step {}", self.state.env_steps)));
        }
        for seq in &s.sequences {
            self.replay.insert(seq);
        }
        self.state.acc.planned += u64::from(s.planned);
        self.state.acc.acted += 1;
        self.state.env_steps += 1;
        if let Some((ret, targets)) = s.ended {
            self.state.acc.episodes += 1;
            self.state.acc.ret += ret;
            self.state.acc.targets += targets;
        }
        Ok(())
    }
}
