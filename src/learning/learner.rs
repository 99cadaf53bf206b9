//! One learner step of MPO(+BC) with a distributional Retrace critic, and
//! BC of the task-agnostic proposal alongside (Alg. 1's learner loop, the paper's App. E).
//! Read top to bottom: targets from the target networks, critic loss, E-step,
//! M-step with trust regions, BC, the backward passes, four optimisers.
//! Parts that read nothing of each other run side by side on the CPU's
//! thread pool ([`side_by_side`]).

use std::collections::HashMap;

use candle_core::{Device, Result, Tensor, Var, D};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};
use serde::{Deserialize, Serialize};

pub use super::metrics::LearnerMetrics;
use super::metrics::{LearnerMetric, COUNT};

use crate::job::{LearnerConfig, PolicyHeadInit};
use super::mpo;
use super::optim::Adam;
use super::replay::Batch;
use super::retrace::{self, Sequence};
use super::rng_state::RngState;
use super::two_hot;
use crate::nets::device::side_by_side;
use crate::nets::{diag_gaussian_log_prob, reduce, DistributionalCritic, GaussianNet, ParamSet};

/// Sizes the networks are built for.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Dims {
    pub obs: usize,
    /// The proprioceptive prefix of the observation (the proposal's input).
    pub proprio: usize,
    pub actions: usize,
}

pub struct Learner {
    pub config: LearnerConfig,
    pub dims: Dims,
    device: Device,
    pub policy: GaussianNet,
    target_policy: GaussianNet,
    pub critic: DistributionalCritic,
    target_critic: DistributionalCritic,
    pub proposal: GaussianNet,
    /// Unconstrained temperature η and multipliers α_μ, α_Σ.
    duals: ParamSet,
    eta: Tensor,
    alpha_mean: Tensor,
    alpha_cov: Tensor,
    policy_opt: Adam,
    critic_opt: Adam,
    dual_opt: Adam,
    proposal_opt: Adam,
    steps: u64,
    /// Noise of the E-step's action samples.
    rng: ChaCha8Rng,
}

impl Learner {
    /// A learner on the CPU.
    pub fn new(config: LearnerConfig, dims: Dims, seed: u64) -> Result<Self> {
        Self::on(&Device::Cpu, config, dims, seed)
    }

    /// A learner whose networks, losses and optimisers live on `device`,
    /// initialised as on the CPU (the same seed gives the same weights).
    pub fn on(device: &Device, config: LearnerConfig, dims: Dims, seed: u64) -> Result<Self> {
        let mut init = ChaCha8Rng::seed_from_u64(seed);
        let c = &config;
        let policy = GaussianNet::new_on(device, dims.obs, &c.policy_hidden, dims.actions, &mut init)?;
        if let PolicyHeadInit::Small { init_std } = c.policy_head {
            // Its own stream, so the other networks start as they would without it.
            policy.start_small(init_std, &mut ChaCha8Rng::seed_from_u64(seed ^ 0x5a11_4ead))?;
        }
        let target_policy = GaussianNet::new_on(device, dims.obs, &c.policy_hidden, dims.actions, &mut init)?;
        target_policy.params.copy_from(&policy.params)?;
        let critic_in = dims.obs + dims.actions;
        let critic = DistributionalCritic::new_on(device, critic_in, &c.critic_hidden, c.bins, c.value_range, &mut init)?;
        let target_critic = DistributionalCritic::new_on(device, critic_in, &c.critic_hidden, c.bins, c.value_range, &mut init)?;
        target_critic.params.copy_from(&critic.params)?;
        let proposal = GaussianNet::new_on(device, dims.proprio, &c.proposal_hidden, dims.actions, &mut init)?;
        let mut duals = ParamSet::on(device);
        let eta = duals.add("eta", vec![mpo::raw_for(c.init_temperature) as f32], &[1])?;
        let alpha_mean = duals.add("alpha_mean", vec![mpo::raw_for(c.init_alpha_mean) as f32], &[1])?;
        let alpha_cov = duals.add("alpha_cov", vec![mpo::raw_for(c.init_alpha_cov) as f32], &[1])?;
        let clip = Some(c.max_grad_norm);
        let policy_opt = Adam::for_params(&policy.params, c.policy_lr, clip)?;
        let critic_opt = Adam::for_params(&critic.params, c.critic_lr, clip)?;
        let dual_opt = Adam::for_params(&duals, c.dual_lr, clip)?;
        let proposal_opt = Adam::for_params(&proposal.params, c.proposal_lr, clip)?;
        let rng = ChaCha8Rng::seed_from_u64(seed ^ 0x5eed_1ea7);
        Ok(Self {
            config,
            dims,
            device: device.clone(),
            policy,
            target_policy,
            critic,
            target_critic,
            proposal,
            duals,
            eta,
            alpha_mean,
            alpha_cov,
            policy_opt,
            critic_opt,
            dual_opt,
            proposal_opt,
            steps: 0,
            rng,
        })
    }

    pub fn device(&self) -> &Device {
        &self.device
    }

    pub fn steps(&self) -> u64 {
        self.steps
    }

    /// One update from `batch` (B sequences of T steps).
    pub fn step(&mut self, batch: &Batch) -> Result<LearnerMetrics> {
        let noise = self.draw_noise(batch)?;
        self.step_with_noise(batch, &noise)
    }

    /// One update from `batch` with the E-step's draws given ([`Self::draw_noise`]'s shape).
    pub fn step_with_noise(&mut self, batch: &Batch, noise: &Tensor) -> Result<LearnerMetrics> {
        let losses = self.losses(batch, noise)?;
        // The critic's loss and the rest of the total share no node that is
        // not detached, so a backward pass from each gives the gradients one
        // pass from their sum gives, bit for bit; the two passes, and then
        // the critic's optimiser and the other three, run side by side on
        // the pool (candle's element-wise ops run on one thread each).
        let (critic_grads, rest_grads) = side_by_side(&self.device, || losses.critic.backward(), || losses.rest.backward());
        let (critic_grads, rest_grads) = (critic_grads?, rest_grads?);
        let (critic_opt, policy_opt, dual_opt, proposal_opt) = (&mut self.critic_opt, &mut self.policy_opt, &mut self.dual_opt, &mut self.proposal_opt);
        let (critic_step, rest_step) = side_by_side(
            &self.device,
            || critic_opt.step(&critic_grads),
            || -> Result<()> {
                policy_opt.step(&rest_grads)?;
                dual_opt.step(&rest_grads)?;
                proposal_opt.step(&rest_grads)?;
                Ok(())
            },
        );
        critic_step?;
        rest_step?;
        self.steps += 1;
        if self.steps % self.config.target_period == 0 {
            self.target_policy.params.copy_from(&self.policy.params)?;
            self.target_critic.params.copy_from(&self.critic.params)?;
        }
        losses.metrics()
    }

    /// The E-step's standard-normal draws for `batch`, `[N, B (T + 1), A]`,
    /// from the learner's own stream (drawn on the CPU on every device).
    pub fn draw_noise(&mut self, batch: &Batch) -> Result<Tensor> {
        let (n, a) = (self.config.action_samples, self.dims.actions);
        let m = batch.obs.len() / self.dims.obs;
        let noise: Vec<f32> = (0..n * m * a).map(|_| StandardNormal.sample(&mut self.rng)).collect();
        Tensor::from_vec(noise, (n, m, a), &self.device)
    }

    /// The step's losses from `batch` and the E-step's `noise`, before any
    /// update, in the order the MPO and Retrace papers state the update: the
    /// target networks' view ([`Self::target_view`]), the Retrace targets
    /// ([`Self::retrace_targets`]), the critic, the E- and M-steps
    /// ([`Self::policy_terms`]), BC for the policy and the proposal.
    pub fn losses(&self, batch: &Batch, noise: &Tensor) -> Result<Losses> {
        let c = &self.config;
        let Dims { obs: o, actions: a, .. } = self.dims;
        let (t, b) = (c.sequence, batch.rewards.len() / c.sequence);
        let m = b * (t + 1);
        let obs = Tensor::from_slice(&batch.obs, (m, o), &self.device)?;
        let sel = Selection { real_steps: batch.real_steps(), real_states: batch.real_states(t), device: &self.device };
        let first_t = |x: &Tensor, w: usize| first_steps(x, b, t, w);
        let obs_t = first_t(&obs, o)?;
        let actions = Tensor::from_slice(&batch.actions, (b * t, a), &self.device)?;

        // The target networks' view and the Retrace targets beside the
        // online networks' forward passes: neither reads the other.
        let (targets, online) = side_by_side(
            &self.device,
            || -> Result<_> {
                let view = self.target_view(batch, noise, &obs, &obs_t, &actions)?;
                let target_probs = self.retrace_targets(batch, &view)?;
                Ok((view, target_probs))
            },
            || -> Result<_> { Ok((self.critic.logits(&obs_t, &actions)?, self.policy.forward(&obs)?, self.proposal.forward(&obs_t)?)) },
        );
        let ((view, target_probs), (logits, (all_mean, all_std), (p_mean, p_std))) = (targets?, online?);
        let critic_loss = || -> Result<Tensor> {
            let cross_entropy = (target_probs * candle_nn::ops::log_softmax(&logits, D::Minus1)?)?.sum(1)?;
            sel.steps(&cross_entropy, 0)?.mean_all()?.neg()
        };
        let (critic_loss, policy) = side_by_side(&self.device, critic_loss, || self.policy_terms(&view, &all_mean, &all_std, &sel));
        let (critic_loss, policy) = (critic_loss?, policy?);

        // BC on the executed actions (eq. 1, 4), for the policy and the proposal.
        let bc_ll = diag_gaussian_log_prob(&actions, &first_t(&all_mean, a)?, &first_t(&all_std, a)?)?;
        let bc_loss = sel.steps(&bc_ll, 0)?.mean_all()?.neg()?;
        let proposal_bc = sel.steps(&diag_gaussian_log_prob(&actions, &p_mean, &p_std)?, 0)?.mean_all()?.neg()?;

        let (weighted_policy, weighted_bc) = ((&policy.policy_loss * c.mpo_weight)?, (&bc_loss * c.bc_weight)?);
        let duals_and_proposal = ((&policy.eta_loss + &policy.alpha_loss)? + &proposal_bc)?;
        let total = (((&critic_loss + &weighted_policy)? + &weighted_bc)? + &duals_and_proposal)?;
        let rest = ((&weighted_policy + &weighted_bc)? + &duals_and_proposal)?;
        let values = &view.values;
        Ok(Losses {
            critic: critic_loss,
            policy: policy.policy_loss,
            bc: bc_loss,
            proposal_bc,
            eta_loss: policy.eta_loss,
            alpha_loss: policy.alpha_loss,
            total,
            rest,
            kl_mean: policy.kl_mean,
            kl_cov: policy.kl_cov,
            eta: policy.eta,
            alpha_mean: policy.alpha_mean,
            alpha_cov: policy.alpha_cov,
            kl_q_rel: policy.kl_q_rel,
            policy_std: sel.states(&all_std, 0)?.mean_all()?.detach(),
            q_mean: match &sel.real_states {
                None => values.iter().map(|&v| v as f64).sum::<f64>() / values.len() as f64,
                Some(i) => i.iter().map(|&k| values[k as usize] as f64).sum::<f64>() / i.len() as f64,
            },
        })
    }

    /// The target networks' view of the batch: N actions per state from π'
    /// (the E-step's samples) and their values under Q'; and, on the host,
    /// each state's value, the logged actions' Q' and their log π'.
    fn target_view(&self, batch: &Batch, noise: &Tensor, obs: &Tensor, obs_t: &Tensor, actions: &Tensor) -> Result<TargetView> {
        let (n, a) = (self.config.action_samples, self.dims.actions);
        let (m, o) = obs.dims2()?;
        let b = batch.rewards.len() / self.config.sequence;
        let sample = || -> Result<_> {
            let (t_mean, t_std) = self.target_policy.forward(obs)?;
            let (t_mean, t_std) = (t_mean.detach(), t_std.detach());
            let sampled = noise.broadcast_mul(&t_std.unsqueeze(0)?)?.broadcast_add(&t_mean.unsqueeze(0)?)?;
            let obs_rep = obs.unsqueeze(0)?.broadcast_as((n, m, o))?.contiguous()?.reshape((n * m, o))?;
            // The critic only ever sees executed, in-range actions.
            let sampled_in_range = sampled.reshape((n * m, a))?.clamp(-1f32, 1f32)?;
            let q_sampled = self.target_critic.mean(&self.target_critic.logits(&obs_rep, &sampled_in_range)?)?;
            Ok((t_mean, t_std, sampled, q_sampled.reshape((n, m))?.t()?.contiguous()?.detach())) // Q' [m, n]
        };
        let logged = || -> Result<_> { Ok(self.target_critic.mean(&self.target_critic.logits(obs_t, actions)?)?.detach()) };
        let (sampled, q_logged) = side_by_side(&self.device, sample, logged);
        let ((t_mean, t_std, sampled, q_sampled), q_logged) = (sampled?, q_logged?);
        let t = self.config.sequence;
        let log_pi = diag_gaussian_log_prob(actions, &first_steps(&t_mean, b, t, a)?, &first_steps(&t_std, b, t, a)?)?;
        // Retrace runs on the host: its three inputs come off the device in one transfer.
        let mut host = Tensor::cat(&[&q_sampled.mean(1)?, &q_logged, &log_pi], 0)?.to_vec1::<f32>()?;
        let log_pi = host.split_off(m + b * t);
        let q_logged = host.split_off(m);
        Ok(TargetView { t_mean, t_std, sampled, q_sampled, values: host, q_logged, log_pi })
    }

    /// Retrace targets per sequence, projected two-hot onto the critic's support.
    fn retrace_targets(&self, batch: &Batch, view: &TargetView) -> Result<Tensor> {
        let c = &self.config;
        let t = c.sequence;
        let b = batch.rewards.len() / t;
        let mut target_probs = Vec::with_capacity(b * t * c.bins);
        let mut g = vec![0.0; t];
        for s in 0..b {
            let f = |v: &[f32], lo: usize, len: usize| v[lo..lo + len].iter().map(|&x| x as f64).collect::<Vec<f64>>();
            let log_ratio: Vec<f64> = (0..t).map(|k| (view.log_pi[s * t + k] - batch.behaviour_log_prob[s * t + k]) as f64).collect();
            let seq = Sequence {
                rewards: &f(&batch.rewards, s * t, t),
                continues: &f(&batch.continues, s * t, t),
                q: &f(&view.q_logged, s * t, t),
                values: &f(&view.values, s * (t + 1), t + 1),
                log_ratio: &log_ratio,
                mask: &f(&batch.mask, s * t, t),
            };
            retrace::targets(&seq, c.discount, c.retrace_lambda, &mut g);
            for &target in &g {
                two_hot::project(target, c.bins, c.value_range, &mut target_probs);
            }
        }
        Tensor::from_vec(target_probs, (b * t, c.bins), &self.device)
    }

    /// MPO's E-step (weights exp(Q/η) over the N samples, η fitted to ε)
    /// and M-step (decoupled mean and covariance, each under its trust
    /// region), over the real states only.
    fn policy_terms(&self, view: &TargetView, all_mean: &Tensor, all_std: &Tensor, sel: &Selection<'_>) -> Result<PolicyTerms> {
        let c = &self.config;
        let n = c.action_samples;
        let q_sampled = sel.states(&view.q_sampled, 0)?;
        let sampled = sel.states(&view.sampled, 1)?;
        let (t_mean, t_std) = (sel.states(&view.t_mean, 0)?, sel.states(&view.t_std, 0)?);

        let eta = mpo::positive(&self.eta)?;
        let eta_loss = mpo::temperature_loss(&q_sampled, &eta, c.epsilon)?;
        let weights = mpo::weights(&q_sampled, &eta)?;
        let kl_q_rel = mpo::relative_e_step_kl(&weights, c.epsilon)?;
        let weights = weights.t()?; // [n, m]

        let (mean, std) = (sel.states(all_mean, 0)?, sel.states(all_std, 0)?);
        let bcast = |x: &Tensor| reduce::repeat_leading(x, n);
        let lp_mean = diag_gaussian_log_prob(&sampled, &bcast(&mean)?, &bcast(&t_std)?)?;
        let lp_cov = diag_gaussian_log_prob(&sampled, &bcast(&t_mean)?, &bcast(&std)?)?;
        let weighted_ll = (weights * (lp_mean + lp_cov)?)?.sum(0)?.mean_all()?;
        let kl_mean = mpo::kl_mean(&mean, &t_mean, &t_std)?;
        let kl_cov = mpo::kl_cov(&std, &t_std)?;
        let (alpha_mean, alpha_cov) = (mpo::positive(&self.alpha_mean)?, mpo::positive(&self.alpha_cov)?);
        let policy_loss = ((weighted_ll.neg()? + alpha_mean.detach().broadcast_mul(&kl_mean)?.sum_all()?)? + alpha_cov.detach().broadcast_mul(&kl_cov)?.sum_all()?)?;
        let alpha_loss = (alpha_mean.broadcast_mul(&(c.epsilon_mean - kl_mean.detach())?)? + alpha_cov.broadcast_mul(&(c.epsilon_cov - kl_cov.detach())?)?)?.sum_all()?;
        Ok(PolicyTerms { policy_loss, alpha_loss, eta_loss, kl_mean, kl_cov, kl_q_rel, eta, alpha_mean, alpha_cov })
    }

    /// Every tensor of the learner (networks, targets, duals, optimiser moments).
    pub fn save_into(&self, map: &mut HashMap<String, Tensor>) -> Result<()> {
        self.policy.params.save_into("policy", map)?;
        self.target_policy.params.save_into("target_policy", map)?;
        self.critic.params.save_into("critic", map)?;
        self.target_critic.params.save_into("target_critic", map)?;
        self.proposal.params.save_into("proposal", map)?;
        self.duals.save_into("duals", map)?;
        self.policy_opt.save_into("opt.policy", map)?;
        self.critic_opt.save_into("opt.critic", map)?;
        self.dual_opt.save_into("opt.duals", map)?;
        self.proposal_opt.save_into("opt.proposal", map)
    }

    pub fn load_from(&mut self, map: &HashMap<String, Tensor>) -> Result<()> {
        self.policy.params.load_from("policy", map)?;
        self.target_policy.params.load_from("target_policy", map)?;
        self.critic.params.load_from("critic", map)?;
        self.target_critic.params.load_from("target_critic", map)?;
        self.proposal.params.load_from("proposal", map)?;
        self.duals.load_from("duals", map)?;
        self.policy_opt.load_from("opt.policy", map)?;
        self.critic_opt.load_from("opt.critic", map)?;
        self.dual_opt.load_from("opt.duals", map)?;
        self.proposal_opt.load_from("opt.proposal", map)
    }

    /// Sets the networks actors act with (the policy, and the critic that
    /// bootstraps a planner's values) to `other`'s: lockstep actors' copy of
    /// the weights, refreshed between rounds while the learner moves on.
    pub fn copy_acting_weights_from(&self, other: &Learner) -> Result<()> {
        self.policy.params.copy_from(&other.policy.params)?;
        self.critic.params.copy_from(&other.critic.params)
    }

    /// Counters and the noise RNG, for a checkpoint's state file.
    pub fn state(&self) -> LearnerState {
        LearnerState { steps: self.steps, rng: RngState::of(&self.rng) }
    }

    pub fn restore_state(&mut self, s: &LearnerState) {
        self.steps = s.steps;
        self.rng = s.rng.restore();
    }

    /// The duals' current values (for tests and logs).
    pub fn dual_vars(&self) -> Vec<&Var> {
        self.duals.vars().collect()
    }

    /// Every parameter a step trains, by the name [`Self::save_into`] saves
    /// it under (`policy.…`, `critic.…`, `proposal.…`, `duals.…`): for
    /// reading a step's gradients by name.
    pub fn trained_params(&self) -> impl Iterator<Item = (String, &Var)> {
        let sets = [("policy", &self.policy.params), ("critic", &self.critic.params), ("proposal", &self.proposal.params), ("duals", &self.duals)];
        sets.into_iter().flat_map(|(prefix, set)| set.named().map(move |(name, var)| (format!("{prefix}.{name}"), var)))
    }
}

/// The first T of each sequence's T + 1 rows (those with a logged action).
fn first_steps(x: &Tensor, b: usize, t: usize, w: usize) -> Result<Tensor> {
    x.reshape((b, t + 1, w))?.narrow(1, 0, t)?.reshape((b * t, w))
}

/// The rows of a batch that are not padding. A short episode's padding (a
/// mask of 0) reaches no loss: the losses average over the real steps and
/// states alone. A batch with no padding skips the selection, and with it
/// a copy of every tensor.
struct Selection<'a> {
    real_steps: Option<Vec<u32>>,
    real_states: Option<Vec<u32>>,
    device: &'a Device,
}

impl Selection<'_> {
    fn pick(&self, x: &Tensor, idx: &Option<Vec<u32>>, dim: usize) -> Result<Tensor> {
        match idx {
            None => Ok(x.clone()),
            Some(i) => x.index_select(&Tensor::from_slice(i, i.len(), self.device)?, dim),
        }
    }

    fn steps(&self, x: &Tensor, dim: usize) -> Result<Tensor> {
        self.pick(x, &self.real_steps, dim)
    }

    fn states(&self, x: &Tensor, dim: usize) -> Result<Tensor> {
        self.pick(x, &self.real_states, dim)
    }
}

/// What the target networks say of a batch ([`Learner::target_view`]).
struct TargetView {
    t_mean: Tensor,
    t_std: Tensor,
    /// N actions per state from π', [n, m, a], and their Q', [m, n].
    sampled: Tensor,
    q_sampled: Tensor,
    /// On the host: V'(s) per state, Q'(s, a) and log π'(a|s) per logged step.
    values: Vec<f32>,
    q_logged: Vec<f32>,
    log_pi: Vec<f32>,
}

/// The E- and M-steps' terms ([`Learner::policy_terms`]).
struct PolicyTerms {
    policy_loss: Tensor,
    alpha_loss: Tensor,
    eta_loss: Tensor,
    kl_mean: Tensor,
    kl_cov: Tensor,
    kl_q_rel: Tensor,
    eta: Tensor,
    alpha_mean: Tensor,
    alpha_cov: Tensor,
}

/// The metrics a step's tensors are logged as (`Losses::logged`): every
/// declared metric but the mean target value, which is on the host already.
const LOGGED: [LearnerMetric; COUNT - 1] = {
    use LearnerMetric::*;
    [CriticLoss, PolicyLoss, BcLoss, ProposalBcLoss, KlMean, KlCov, Temperature, AlphaMean, AlphaCov, KlQRel, PolicyStd]
};

/// One step's losses (scalars, on the learner's device) and the values
/// logged beside them, before the backward pass.
pub struct Losses {
    pub critic: Tensor,
    /// The MPO policy loss with its α-weighted KL terms (before `mpo_weight`).
    pub policy: Tensor,
    pub bc: Tensor,
    pub proposal_bc: Tensor,
    pub eta_loss: Tensor,
    pub alpha_loss: Tensor,
    /// The whole loss: critic + α·policy + β·BC + the duals' losses + the proposal's BC.
    pub total: Tensor,
    /// `total` without the critic's loss: what the step backpropagates
    /// beside the critic's.
    pub rest: Tensor,
    pub kl_mean: Tensor,
    pub kl_cov: Tensor,
    /// The duals' positive values η, α_μ, α_Σ.
    pub eta: Tensor,
    pub alpha_mean: Tensor,
    pub alpha_cov: Tensor,
    pub kl_q_rel: Tensor,
    pub policy_std: Tensor,
    pub q_mean: f64,
}

impl Losses {
    /// The tensors logged as the metrics of `LOGGED`, in its order.
    fn logged(&self) -> [&Tensor; COUNT - 1] {
        [&self.critic, &self.policy, &self.bc, &self.proposal_bc, &self.kl_mean, &self.kl_cov, &self.eta, &self.alpha_mean, &self.alpha_cov, &self.kl_q_rel, &self.policy_std]
    }

    /// The logged values, read off the device in one transfer.
    pub fn metrics(&self) -> Result<LearnerMetrics> {
        let flat = self.logged().iter().map(|x| x.flatten_all()?.narrow(0, 0, 1)).collect::<Result<Vec<_>>>()?;
        let values = Tensor::cat(&flat, 0)?.to_vec1::<f32>()?;
        let mut m: LearnerMetrics = LOGGED.into_iter().zip(values).map(|(metric, v)| (metric, f64::from(v))).collect();
        m[LearnerMetric::QMean] = self.q_mean;
        Ok(m)
    }
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct LearnerState {
    pub steps: u64,
    pub rng: RngState,
}

#[cfg(test)]
mod tests;

#[cfg(test)]
mod speed_probe;
