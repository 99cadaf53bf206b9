//! The simulator itself as the planner's model: particles are full MuJoCo
//! states stepped in parallel, one `MjData` per worker, no allocation per step.

use std::sync::Arc;

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;

use super::{add_reward, Model, RootView};
use crate::bodies::Body;
use crate::env::observe;
use crate::sim::{self, Data};
use crate::tasks::{Goal, Reward, Task};

/// Chunks of particles per worker thread (see [`GroundTruth::for_current_pool`]).
/// Every parallel pass over the chunks splits down to single chunks
/// (`with_max_len(1)`): rayon would otherwise run a run of several chunks
/// as one piece no idle thread can steal from, and the other thread would
/// wait for it at the end of the pass.
pub const CHUNKS_PER_THREAD: usize = 16;
/// The fewest particles a chunk steps (see `GroundTruth::chunk_rows`).
pub const MIN_CHUNK_ROWS: usize = 8;

pub struct GroundTruth {
    body: Arc<dyn Body>,
    task: Arc<dyn Task>,
    workers: Vec<Data>,
    /// The goal observations are computed against, copied from the env at each plan.
    goal: Goal,
    /// Length of the MuJoCo state; a particle's row has one more number, its fallen flag.
    sim_len: usize,
    state_len: usize,
    obs_len: usize,
    ctrl: Vec<f64>,
    /// Whether a particle that meets the body's fall condition is terminal
    /// (earns no further reward in the planners); off by default, since the
    /// paper does not say.
    terminate_on_fall: bool,
}

impl GroundTruth {
    /// `workers` MjData instances step disjoint chunks of particles in parallel.
    pub fn new(body: Arc<dyn Body>, task: Arc<dyn Task>, workers: usize) -> Self {
        let scene = body.scene().clone();
        let workers: Vec<Data> = (0..workers.max(1)).map(|_| Data::new(scene.clone())).collect();
        let sim_len = sim::state_len(&scene);
        let obs_len = body.proprio_layout().len() + task.layout().len();
        // As the env does before its first reset; `root_state` replaces it before every plan.
        let goal = task.new_goal(body.as_ref(), &workers[0], 0, &mut ChaCha8Rng::seed_from_u64(0));
        Self { body, task, workers, goal, sim_len, state_len: sim_len + 1, obs_len, ctrl: Vec::new(), terminate_on_fall: false }
    }

    /// Makes particles that meet the body's fall condition terminal.
    pub fn with_fall_termination(mut self, on: bool) -> Self {
        self.terminate_on_fall = on;
        self
    }

    /// One `MjData` per chunk, `CHUNKS_PER_THREAD` chunks per thread of the
    /// current rayon pool: particles differ in cost (contacts), and smaller
    /// chunks let work stealing even the threads out.
    pub fn for_current_pool(body: Arc<dyn Body>, task: Arc<dyn Task>) -> Self {
        Self::new(body, task, CHUNKS_PER_THREAD * rayon::current_num_threads())
    }

    /// Particles per chunk: spread over every `MjData`, but never fewer than
    /// `MIN_CHUNK_ROWS`, below which scheduling costs more than it evens out.
    fn chunk_rows(&self, rows: usize) -> usize {
        rows.div_ceil(self.workers.len()).max(MIN_CHUNK_ROWS)
    }
}

/// What stepping one particle reads, shared by the parallel workers.
#[derive(Clone, Copy)]
pub(crate) struct Particles<'a> {
    body: &'a dyn Body,
    task: &'a dyn Task,
    goal: &'a Goal,
    terminate_on_fall: bool,
}

impl<'a> Particles<'a> {
    pub(crate) fn new(body: &'a dyn Body, task: &'a dyn Task, goal: &'a Goal, terminate_on_fall: bool) -> Self {
        Self { body, task, goal, terminate_on_fall }
    }

    /// One control step of the particle whose row is `row` (its MuJoCo
    /// state, then its fallen flag): restored into `data`, stepped under
    /// `ctrl`, observed into `o` and saved back. What SMC's every step
    /// does for every particle; returns the numerical warnings raised.
    pub(crate) fn step_row(&self, data: &mut Data, row: &mut [f64], ctrl: &[f64], o: &mut [f64]) -> u64 {
        let (s, fallen) = row.split_at_mut(row.len() - 1);
        sim::restore_state(data, s);
        let warnings = self.control_step(data, ctrl, o, &mut fallen[0], &mut false, false);
        sim::save_state(data, s);
        warnings
    }

    /// The observation of the state in `data` (kinematics computed first).
    fn observe(&self, data: &mut Data, o: &mut [f64]) {
        data.kinematics();
        self.observe_computed(data, o);
    }

    /// The observation of the state in `data`, its kinematics already computed.
    fn observe_computed(&self, data: &mut Data, o: &mut [f64]) {
        self.body.compute_observed(data);
        observe(self.body, self.task, self.goal, data, o);
    }

    /// One control step of the particle in `data` under `ctrl`, its new
    /// observation into `o`, and its fallen flag set if it fell. Returns
    /// the numerical warnings raised.
    ///
    /// In a rollout, a step followed by another (`stage_next`) computes
    /// the new state's first half step (`mj_step1`, kinematics included)
    /// for the observation and keeps it for the next step, which then does
    /// not redo it; `staged` says whether the state in `data` has its half
    /// step computed. Bit for bit as unstaged steps. A state `mj_step1`
    /// would reset as diverged is observed as it is and left unstaged.
    fn control_step(&self, data: &mut Data, ctrl: &[f64], o: &mut [f64], fallen: &mut f64, staged: &mut bool, stage_next: bool) -> u64 {
        let substeps = self.body.substeps();
        let warnings = if *staged { sim::control_step_staged(data, ctrl, substeps) } else { sim::control_step(data, ctrl, substeps) };
        *staged = stage_next && !sim::state_is_bad(data);
        if *staged {
            sim::stage_step(data);
            self.observe_computed(data, o);
        } else {
            self.observe(data, o);
        }
        if self.terminate_on_fall && self.body.has_fallen(data) {
            *fallen = 1.0;
        }
        warnings
    }
}

impl GroundTruth {
    /// Normalised actions mapped onto actuator controls into `self.ctrl`, as the env maps them.
    fn map_controls(&mut self, actions: &[f64]) {
        let al = self.body.action_len();
        self.ctrl.resize(actions.len(), 0.0);
        for (a, c) in actions.chunks(al).zip(self.ctrl.chunks_mut(al)) {
            self.body.action_to_ctrl(a, c);
        }
    }

    /// What the workers share, the workers' own `MjData`s, and the
    /// controls [`GroundTruth::map_controls`] wrote.
    fn particles(&mut self) -> (Particles<'_>, &mut [Data], &[f64]) {
        let shared = Particles::new(self.body.as_ref(), self.task.as_ref(), &self.goal, self.terminate_on_fall);
        (shared, &mut self.workers, &self.ctrl)
    }
}

impl Model for GroundTruth {
    fn root_state(&mut self, root: &RootView<'_>, out: &mut Vec<f64>) {
        let physics = root.physics.expect("the ground-truth model starts from the simulator's state");
        out.resize(self.state_len, 0.0);
        out[..self.sim_len].copy_from_slice(physics);
        out[self.sim_len] = 0.0;
        self.goal = root.goal.clone();
    }

    fn terminal(&self, state: &[f64]) -> bool {
        state[self.sim_len] != 0.0
    }

    fn state_len(&self) -> usize {
        self.state_len
    }

    fn obs_len(&self) -> usize {
        self.obs_len
    }

    fn action_len(&self) -> usize {
        self.body.action_len()
    }

    fn observe(&mut self, states: &[f64], obs: &mut [f64]) {
        let (sl, ol) = (self.state_len, self.obs_len);
        let rows = self.chunk_rows(states.len() / sl);
        let sim_len = self.sim_len;
        let (particles, workers, _) = self.particles();
        states
            .par_chunks(rows * sl)
            .zip(obs.par_chunks_mut(rows * ol))
            .zip(workers.par_iter_mut())
            .with_max_len(1)
            .for_each(|((states, obs), data)| {
                for (s, o) in states.chunks(sl).zip(obs.chunks_mut(ol)) {
                    sim::restore_state(data, &s[..sim_len]);
                    particles.observe(data, o);
                }
            });
    }

    fn step(&mut self, states: &mut [f64], actions: &[f64], next_obs: &mut [f64]) -> u64 {
        let (sl, ol, al) = (self.state_len, self.obs_len, self.body.action_len());
        let rows = self.chunk_rows(states.len() / sl);
        self.map_controls(actions);
        let (particles, workers, ctrl) = self.particles();
        states
            .par_chunks_mut(rows * sl)
            .zip(ctrl.par_chunks(rows * al))
            .zip(next_obs.par_chunks_mut(rows * ol))
            .zip(workers.par_iter_mut())
            .with_max_len(1)
            .map(|(((states, actions), obs), data)| {
                let rows = states.chunks_mut(sl).zip(actions.chunks(al)).zip(obs.chunks_mut(ol));
                rows.map(|((s, a), o)| particles.step_row(data, s, a, o)).sum::<u64>()
            })
            .sum()
    }

    /// Each chunk of particles rolls through the whole horizon on one
    /// thread, each particle restored once and stepped `horizon` times
    /// (bit for bit as restoring it before every step: the integration
    /// state determines the step), with no barrier between steps. Between
    /// steps, the half step the observation needs is the next step's first
    /// (`mj_step1`), not kinematics computed again: the same physics as
    /// raw stepping, plus kinematics once per rollout.
    fn rollout(&mut self, states: &mut [f64], obs: &mut [f64], plans: &[f64], horizon: usize, reward: &dyn Reward, returns: &mut [f64]) -> u64 {
        let (sl, ol, al) = (self.state_len, self.obs_len, self.body.action_len());
        let (s, plan_len) = (returns.len(), horizon * al);
        let rows = self.chunk_rows(s);
        self.map_controls(plans);
        let (sim_len, can_stage) = (self.sim_len, sim::can_stage(self.body.scene()));
        let (particles, workers, ctrl) = self.particles();
        states
            .par_chunks_mut(rows * sl)
            .zip(obs.par_chunks_mut(rows * ol))
            .zip(plans.par_chunks(rows * plan_len).zip(ctrl.par_chunks(rows * plan_len)))
            .zip(returns.par_chunks_mut(rows))
            .zip(workers.par_iter_mut())
            .with_max_len(1)
            .map(|((((states, obs), (plans, ctrls)), returns), data)| {
                let (mut warnings, mut next) = (0, vec![0.0; ol]);
                for (k, ret) in returns.iter_mut().enumerate() {
                    let (s, fallen) = states[k * sl..(k + 1) * sl].split_at_mut(sim_len);
                    let o = &mut obs[k * ol..(k + 1) * ol];
                    sim::restore_state(data, s);
                    let mut staged = false;
                    for t in 0..horizon {
                        let terminal = fallen[0] != 0.0;
                        let at = k * plan_len + t * al;
                        let stage_next = can_stage && t + 1 < horizon;
                        warnings += particles.control_step(data, &ctrls[at..at + al], &mut next, &mut fallen[0], &mut staged, stage_next);
                        if !terminal {
                            add_reward(ret, reward.reward(o, &plans[at..at + al], &next));
                        }
                        o.copy_from_slice(&next);
                    }
                    sim::save_state(data, s);
                }
                warnings
            })
            .sum()
    }
}
