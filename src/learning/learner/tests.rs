use super::*;
use crate::learning::replay::{Replay, SequenceShape};
use rand::Rng;

fn tiny_config() -> LearnerConfig {
    LearnerConfig {
        policy_hidden: vec![16],
        critic_hidden: vec![16],
        proposal_hidden: vec![16],
        batch: 4,
        sequence: 3,
        action_samples: 5,
        ..LearnerConfig::default()
    }
}

/// The walking-like sizes most tests use.
const DIMS: Dims = Dims { obs: 6, proprio: 4, actions: 2 };

fn filled_replay(dims: Dims, t: usize) -> Replay {
    let shape = SequenceShape { steps: t, obs: dims.obs, actions: dims.actions };
    let mut replay = Replay::new(shape, 100);
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    for _ in 0..20 {
        let mut u = |n: usize| (0..n).map(|_| rng.random_range(-1.0f32..1.0)).collect::<Vec<f32>>();
        let seq = Batch::whole(u((t + 1) * dims.obs), u(t * dims.actions), u(t).iter().map(|x| x + 1.0).collect(), vec![1.0; t], vec![-1.0; t]);
        replay.insert(&seq);
    }
    replay
}

/// The tiny learner of `seed` after `steps` updates from a filled replay
/// (T = 3), with that replay and the sampling stream of `sampling_seed` past them.
fn stepped_learner(seed: u64, steps: usize, sampling_seed: u64) -> (Learner, Replay, ChaCha8Rng) {
    let replay = filled_replay(DIMS, 3);
    let mut rng = ChaCha8Rng::seed_from_u64(sampling_seed);
    let mut learner = Learner::new(tiny_config(), DIMS, seed).unwrap();
    for _ in 0..steps {
        learner.step(&replay.sample(4, &mut rng).unwrap()).unwrap();
    }
    (learner, replay, rng)
}

fn all_tensors(l: &Learner) -> Vec<(String, Vec<f32>)> {
    let mut map = HashMap::new();
    l.save_into(&mut map).unwrap();
    let mut v: Vec<(String, Vec<f32>)> = map
        .into_iter()
        .filter(|(_, t)| t.dtype() == candle_core::DType::F32)
        .map(|(k, t)| (k, t.flatten_all().unwrap().to_vec1::<f32>().unwrap()))
        .collect();
    v.sort_by(|a, b| a.0.cmp(&b.0));
    v
}

#[test]
fn a_checkpointed_learner_continues_bit_identically() {
    let (mut a, replay, mut rng) = stepped_learner(7, 3, 11);
    let mut map = HashMap::new();
    a.save_into(&mut map).unwrap();
    let state = a.state();
    let mut b = Learner::new(tiny_config(), DIMS, 99).unwrap();
    b.load_from(&map).unwrap();
    b.restore_state(&state);
    assert_eq!(all_tensors(&a), all_tensors(&b));
    let batch = replay.sample(4, &mut rng).unwrap();
    let (ma, mb) = (a.step(&batch).unwrap(), b.step(&batch).unwrap());
    assert_eq!(ma, mb);
    assert_eq!(all_tensors(&a), all_tensors(&b));
}

#[test]
fn padding_reaches_no_loss() {
    // Two sequences of T = 3; the second has one real step, then padding.
    let replay = filled_replay(DIMS, 3);
    let mut batch = replay.sample(2, &mut ChaCha8Rng::seed_from_u64(2)).unwrap();
    batch.mask = vec![1.0, 1.0, 1.0, 1.0, 0.0, 0.0];
    batch.continues[3] = 0.0;
    let mut l = Learner::new(tiny_config(), DIMS, 9).unwrap();
    let noise = l.draw_noise(&batch).unwrap();
    let scalars = |x: &Losses| -> Vec<f32> {
        [&x.critic, &x.policy, &x.bc, &x.proposal_bc, &x.eta_loss, &x.kl_mean, &x.kl_cov, &x.kl_q_rel].iter().map(|t| t.sum_all().unwrap().to_scalar::<f32>().unwrap()).collect()
    };
    let clean = scalars(&l.losses(&batch, &noise).unwrap());
    // Garbage in every padded step and the states only padding reached (4 + 2.. of the second).
    let mut garbage = batch.clone();
    for k in [4, 5] {
        garbage.rewards[k] = 1e3;
        garbage.actions[k * 2..k * 2 + 2].copy_from_slice(&[0.9, -0.9]);
        garbage.behaviour_log_prob[k] = 50.0;
    }
    for v in &mut garbage.obs[(4 + 2) * 6..] {
        *v = 7.0;
    }
    assert_eq!(scalars(&l.losses(&garbage, &noise).unwrap()), clean, "a padded step changed a loss");
    // Unmasked, the same garbage does change them: the check above can fail.
    garbage.mask = vec![1.0; 6];
    assert_ne!(scalars(&l.losses(&garbage, &noise).unwrap()), clean);
}

#[test]
fn one_step_moves_every_trained_parameter() {
    // The first layer and its layer norm included: candle-nn's fused
    // layer norm has no backward pass and would leave them at their start.
    let replay = filled_replay(DIMS, 3);
    let mut l = Learner::new(tiny_config(), DIMS, 7).unwrap();
    let before = all_tensors(&l);
    l.step(&replay.sample(4, &mut ChaCha8Rng::seed_from_u64(1)).unwrap()).unwrap();
    let after = all_tensors(&l);
    let trained = |name: &str| ["policy.", "critic.", "proposal.", "duals."].iter().any(|p| name.starts_with(p));
    let mut checked = 0;
    for ((name, b), (_, a)) in before.iter().zip(&after).filter(|((n, _), _)| trained(n)) {
        assert_ne!(a, b, "{name} did not move");
        checked += 1;
    }
    assert!(checked >= 20, "only {checked} parameters checked");
}

#[test]
fn bc_raises_the_log_likelihood_of_its_data() {
    let replay = filled_replay(DIMS, 3);
    let config = LearnerConfig { bc_weight: 1.0, mpo_weight: 0.0, policy_lr: 3e-3, proposal_lr: 3e-3, ..tiny_config() };
    let mut l = Learner::new(config, DIMS, 5).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let fixed = replay.sample(8, &mut rng).unwrap();
    let first = l.step(&fixed).unwrap();
    let mut last = first;
    for _ in 0..150 {
        last = l.step(&fixed).unwrap();
    }
    let bc = |m: &LearnerMetrics| m[LearnerMetric::BcLoss];
    assert!(bc(&last) < bc(&first) - 0.3, "policy BC loss {} → {}", bc(&first), bc(&last));
    let proposal_bc = |m: &LearnerMetrics| m[LearnerMetric::ProposalBcLoss];
    assert!(proposal_bc(&last) < proposal_bc(&first) - 0.3, "proposal BC loss {} → {}", proposal_bc(&first), proposal_bc(&last));
}

#[test]
fn the_critic_learns_the_return_of_a_constant_reward() {
    // r = 1 everywhere, no termination: Q → 1/(1 − γ) = 10 with γ = 0.9.
    let mut replay = filled_replay(DIMS, 3);
    let mut rng = ChaCha8Rng::seed_from_u64(2);
    for _ in 0..100 {
        let mut seq = replay.sample(1, &mut rng).unwrap();
        seq.rewards = vec![1.0; 3];
        replay.insert(&seq);
    }
    let config = LearnerConfig { discount: 0.9, critic_lr: 1e-2, target_period: 5, value_range: [0.0, 30.0], ..tiny_config() };
    let mut l = Learner::new(config, DIMS, 5).unwrap();
    let mut m = LearnerMetrics::default();
    for _ in 0..800 {
        m = l.step(&replay.sample(4, &mut rng).unwrap()).unwrap();
    }
    assert!((m[LearnerMetric::QMean] - 10.0).abs() < 1.5, "Q = {}", m[LearnerMetric::QMean]);
}

/// Each declared metric is logged once: the tensors' list and the mean target value cover them all.
#[test]
fn every_declared_metric_is_logged_once() {
    let mut logged: Vec<LearnerMetric> = LOGGED.into_iter().chain([LearnerMetric::QMean]).collect();
    logged.sort();
    assert_eq!(logged, LearnerMetric::ALL.to_vec());
}

/// The logged σ is the online policy's over the batch, before the step
/// moves it: a small head's first step logs its initial σ.
#[test]
fn the_logged_policy_sigma_is_the_heads_before_the_step() {
    let replay = filled_replay(DIMS, 3);
    let mut rng = ChaCha8Rng::seed_from_u64(4);
    for init_std in [0.02, 0.3] {
        let config = LearnerConfig { policy_head: PolicyHeadInit::Small { init_std }, ..tiny_config() };
        let mut l = Learner::new(config, DIMS, 9).unwrap();
        let first = l.step(&replay.sample(4, &mut rng).unwrap()).unwrap()[LearnerMetric::PolicyStd];
        assert!((first - init_std).abs() < 0.1 * init_std, "σ {first} against {init_std}");
    }
}

#[test]
fn a_small_policy_head_starts_at_the_middle_with_its_sigma_and_leaves_the_rest_alone() {
    let dims = Dims { obs: 6, proprio: 4, actions: 3 };
    let small = LearnerConfig { policy_head: PolicyHeadInit::Small { init_std: 0.05 }, ..tiny_config() };
    let (uniform, small) = (Learner::new(tiny_config(), dims, 7).unwrap(), Learner::new(small, dims, 7).unwrap());
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let obs: Vec<f32> = (0..50 * dims.obs).map(|_| rng.random_range(-3.0f32..3.0)).collect();
    let obs = Tensor::from_vec(obs, (50, dims.obs), &Device::Cpu).unwrap();
    let (mean, std) = small.policy.forward(&obs).unwrap();
    let (mean, std) = (mean.flatten_all().unwrap().to_vec1::<f32>().unwrap(), std.flatten_all().unwrap().to_vec1::<f32>().unwrap());
    assert!(mean.iter().all(|m| m.abs() < 0.05), "{mean:?}");
    assert!(std.iter().all(|s| (s - 0.05).abs() < 0.005), "{std:?}");
    // The uniform head's start is far from both.
    let (u_mean, u_std) = uniform.policy.forward(&obs).unwrap();
    assert!(u_mean.abs().unwrap().max_all().unwrap().to_scalar::<f32>().unwrap() > 0.1);
    assert!(u_std.min_all().unwrap().to_scalar::<f32>().unwrap() > 0.2);
    // Only the policy's (and its target's) head differs.
    for ((name, a), (_, b)) in all_tensors(&uniform).iter().zip(&all_tensors(&small)) {
        let head = name.starts_with("policy.head") || name.starts_with("target_policy.head");
        assert_eq!(a != b, head, "{name}");
    }
    // The default is left out of the serialised config: the jobs that never set it keep their ids.
    assert!(!serde_json::to_string(&tiny_config()).unwrap().contains("policy_head"));
    let back: LearnerConfig = serde_yaml::from_str("policy_head: {init: small, init_std: 0.05}").unwrap();
    assert_eq!(back.policy_head, PolicyHeadInit::Small { init_std: 0.05 });
    let uniform: LearnerConfig = serde_yaml::from_str("policy_head: {init: uniform}").unwrap();
    assert!(uniform.policy_head.is_uniform());
    // A σ under the uniform start would be ignored: it is refused.
    assert!(serde_yaml::from_str::<LearnerConfig>("policy_head: {init: uniform, init_std: 0.05}").is_err());
}

/// The step backpropagates the critic's loss and the rest of the total in
/// two passes: each parameter's gradient must be the one a single pass from
/// the total gives, bit for bit, and each parameter must get it from
/// exactly one of the two.
#[test]
fn the_two_backward_passes_give_the_single_pass_gradients_bit_for_bit() {
    // After two updates the policy is off its target, so the KL terms have gradients too.
    let (mut learner, replay, mut rng) = stepped_learner(5, 2, 12);
    let batch = replay.sample(4, &mut rng).unwrap();
    let noise = learner.draw_noise(&batch).unwrap();
    let losses = learner.losses(&batch, &noise).unwrap();
    let (single, critic, rest) = (losses.total.backward().unwrap(), losses.critic.backward().unwrap(), losses.rest.backward().unwrap());
    let bits = |t: &Tensor| t.flatten_all().unwrap().to_vec1::<f32>().unwrap().iter().map(|v| v.to_bits()).collect::<Vec<_>>();
    let (mut from_critic, mut from_rest) = (0, 0);
    for (name, var) in learner.trained_params() {
        let want = single.get(var).unwrap_or_else(|| panic!("{name}: no gradient from the total"));
        let got = match (critic.get(var), rest.get(var)) {
            (Some(g), None) => {
                from_critic += 1;
                g
            }
            (None, Some(g)) => {
                from_rest += 1;
                g
            }
            (c, r) => panic!("{name}: a gradient from the critic's pass {} and from the rest's {}", c.is_some(), r.is_some()),
        };
        assert!(bits(got) == bits(want), "{name}: the two passes' gradient differs from the single pass's");
    }
    assert!(from_critic > 0 && from_rest > 0, "{from_critic} parameters from the critic's pass, {from_rest} from the rest's");
}
