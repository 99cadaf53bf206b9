//! PETS-style models (Figs. 17-19): a stochastic network's NLL is the
//! Gaussian one by hand, its log-variance stays inside its learned bounds,
//! it learns the noise level of noisy data, and planning samples through
//! it; an ensemble steps particle i through member i mod K and keeps every
//! member through a checkpoint.

use std::collections::HashMap;

use candle_core::Tensor;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};

use mbrl_amortize::bodies::BodyKind;
use mbrl_amortize::learning::{ModelBatch, ModelConfig, ModelLearner};
use mbrl_amortize::models::learned::{DynamicsLayout, DynamicsNet, LearnedModel, Scales};
use mbrl_amortize::models::Model;
use mbrl_amortize::nets::{rows_to_tensor, tensor_to_rows};
use mbrl_amortize::tasks::TaskKind;

/// Two joints (angles, velocities) and a 1-d group, one action, dt = 0.5.
fn layout() -> DynamicsLayout {
    DynamicsLayout { groups: vec![0..2, 2..4, 4..5], angles: 0, velocities: 1, proprio_len: 5, action_len: 1, dt: 0.5 }
}

fn t(rows: &[f64], cols: usize) -> Tensor {
    rows_to_tensor(rows, cols).unwrap()
}

#[test]
fn the_nll_is_the_gaussian_one_and_log_variances_stay_in_their_bounds() {
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let scales = Scales { mean: vec![0.1; 5], std: vec![2.0; 5], rate: vec![0.5, 1.0, 1.5, 2.0, 3.0] };
    let net = DynamicsNet::stochastic(layout(), &[8], scales.clone(), &mut rng).unwrap();
    assert!(net.is_stochastic());
    let states: Vec<Tensor> = (0..3).map(|i| t(&[i as f64, 0.5, -1.0, 0.25 * i as f64, 1.0, 0.0, 0.1, 0.2, 0.3, 0.4], 5)).collect();
    let actions: Vec<Tensor> = (0..2).map(|i| t(&[0.1 * i as f64, -0.5], 1)).collect();
    let loss = net.nll_loss(&states, &actions).unwrap().to_scalar::<f32>().unwrap() as f64;
    // By hand: per step, the mean of e²/σ² + log σ² with e the error over rate·dt, then + 0.01 (Σ max − Σ min).
    let mut want = 0.0;
    for k in 0..2 {
        let (mean, logvar) = net.step_with_logvar(&states[k], &actions[k]).unwrap();
        let (mean, logvar, truth) = (tensor_to_rows(&mean).unwrap(), tensor_to_rows(&logvar.unwrap()).unwrap(), tensor_to_rows(&states[k + 1]).unwrap());
        let mut sum = 0.0;
        for i in 0..10 {
            let e = (truth[i] - mean[i]) / (scales.rate[i % 5] * 0.5);
            sum += e * e * (-logvar[i]).exp() + logvar[i];
            assert!((-10.0 - 1e-4..=0.5 + 1e-4).contains(&logvar[i]), "inside the initial bounds: {}", logvar[i]);
        }
        want += sum / 10.0 / 2.0;
    }
    want += 0.01 * 5.0 * (0.5 - -10.0);
    assert!((loss - want).abs() < 1e-3 * want.abs(), "{loss} vs {want}");
    // Zero noise: the sample is the mean.
    let zero = t(&[0.0; 10], 5);
    let sampled = tensor_to_rows(&net.sample_step(&states[0], &actions[0], &zero).unwrap()).unwrap();
    let mean = tensor_to_rows(&net.step(&states[0], &actions[0]).unwrap()).unwrap();
    assert_eq!(sampled, mean);
    // A saved stochastic network loads as one, with its bounds.
    let mut map = HashMap::new();
    net.save_into("d", &mut map).unwrap();
    let back = DynamicsNet::load(layout(), &[8], "d", &map).unwrap();
    assert!(back.is_stochastic());
    assert_eq!(tensor_to_rows(&back.step(&states[1], &actions[1]).unwrap()).unwrap(), tensor_to_rows(&net.step(&states[1], &actions[1]).unwrap()).unwrap());
}

/// Data whose next state is the state plus Gaussian noise of a known std:
/// the trained network's predicted std approaches it, for the noisy number
/// and not for the exact one.
#[test]
fn a_stochastic_model_learns_the_noise_of_its_data() {
    let layout = DynamicsLayout { groups: vec![0..1, 1..2, 2..3], angles: 0, velocities: 1, proprio_len: 3, action_len: 1, dt: 1.0 };
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    let scales = Scales::unit(3);
    let config = ModelConfig { hidden: vec![16], kinematics_hidden: vec![], learning_rate: 3e-3, batch: 64, sequence: 2, stochastic: true, ..ModelConfig::default() };
    let net = DynamicsNet::stochastic(layout.clone(), &config.hidden, scales, &mut rng).unwrap();
    let mut learner = ModelLearner::new(net, None, &config).unwrap();
    let noise = 0.3;
    // s = (q, q̇, x): q̇ stays 0 (so q stays), x moves by N(0, 0.3²).
    let sample = |rng: &mut ChaCha8Rng| {
        let x: f64 = rng.random_range(-1.0..1.0);
        let z: f64 = StandardNormal.sample(rng);
        (vec![0.0, 0.0, x, 0.0, 0.0, x + noise * z], vec![rng.random_range(-1.0..1.0)])
    };
    for _ in 0..800 {
        let data: Vec<(Vec<f64>, Vec<f64>)> = (0..64).map(|_| sample(&mut rng)).collect();
        let batch = ModelBatch { states: data.iter().map(|d| d.0.as_slice()).collect(), actions: data.iter().map(|d| d.1.as_slice()).collect(), steps: 2 };
        learner.step(&batch).unwrap();
    }
    let (net, _) = learner.into_nets();
    let (_, logvar) = net.step_with_logvar(&t(&[0.0, 0.0, 0.2], 3), &t(&[0.0], 1)).unwrap();
    let lv = tensor_to_rows(&logvar.unwrap()).unwrap();
    let std_x = (0.5 * lv[2]).exp();
    assert!((std_x - noise).abs() < 0.1, "predicted std {std_x} vs the data's {noise}");
    assert!((0.5 * lv[1]).exp() < 0.1, "the exact number's std is small: {}", (0.5 * lv[1]).exp());
}

fn ant_model(members: usize, stochastic: bool) -> (LearnedModel, Vec<DynamicsNet>, usize) {
    let body = BodyKind::Ant.load().unwrap();
    let task = TaskKind::WalkForward.make(body.as_ref()).unwrap();
    let env = mbrl_amortize::env::Env::new(body.clone(), task);
    let layout = DynamicsLayout::of(body.as_ref());
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let nets: Vec<DynamicsNet> = (0..members)
        .map(|_| {
            if stochastic {
                DynamicsNet::stochastic(layout.clone(), &[32], Scales::unit(layout.proprio_len), &mut rng).unwrap()
            } else {
                DynamicsNet::new(layout.clone(), &[32], Scales::unit(layout.proprio_len), &mut rng).unwrap()
            }
        })
        .collect();
    let model = LearnedModel::new(nets[0].clone(), None, body.as_ref(), env.layout()).unwrap().with_ensemble(nets[1..].to_vec());
    (model, nets, env.layout().len())
}

#[test]
fn an_ensemble_steps_particle_i_through_member_i_mod_k() {
    let (mut model, nets, obs_len) = ant_model(3, false);
    assert!(!model.samples(), "deterministic members draw nothing");
    let rows = 7;
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let mut states: Vec<f64> = (0..rows * obs_len).map(|_| rng.random_range(-0.5..0.5)).collect();
    let before = states.clone();
    let actions: Vec<f64> = (0..rows * 8).map(|_| rng.random_range(-1.0..1.0)).collect();
    let mut next = vec![0.0; rows * obs_len];
    model.step(&mut states, &actions, &mut next);
    let p = nets[0].layout().proprio_len;
    for i in 0..rows {
        let alone = nets[i % 3].step(&t(&before[i * obs_len..i * obs_len + p], p), &t(&actions[i * 8..(i + 1) * 8], 8)).unwrap();
        let alone = tensor_to_rows(&alone).unwrap();
        for (a, b) in alone.iter().zip(&next[i * obs_len..i * obs_len + p]) {
            assert!((a - b).abs() < 1e-5, "row {i}: member {} predicts {a}, the ensemble {b}", i % 3);
        }
    }
}

#[test]
fn a_stochastic_model_samples_reproducibly_from_its_seed() {
    let (mut model, _, obs_len) = ant_model(1, true);
    assert!(model.samples());
    let rows = 4;
    let start: Vec<f64> = (0..rows * obs_len).map(|i| (i as f64 * 0.01).sin() * 0.3).collect();
    let actions = vec![0.2; rows * 8];
    let mut run = |seed: u64| {
        model.reseed(seed);
        let mut s = start.clone();
        let mut next = vec![0.0; rows * obs_len];
        model.step(&mut s, &actions, &mut next);
        next
    };
    let (a, b, c) = (run(1), run(1), run(2));
    assert_eq!(a, b, "the same seed, the same draws");
    assert_ne!(a, c, "another seed, other draws");
}

#[test]
fn an_ensemble_learner_keeps_every_member_through_a_checkpoint() {
    let body = BodyKind::Ant.load().unwrap();
    let layout = DynamicsLayout::of(body.as_ref());
    let config = ModelConfig { hidden: vec![16], kinematics_hidden: vec![16], ensemble: 3, stochastic: true, batch: 4, ..ModelConfig::default() };
    let mut rng = ChaCha8Rng::seed_from_u64(2);
    let mut learner = ModelLearner::build(&body, false, Scales::unit(layout.proprio_len), &config, &mut rng).unwrap();
    assert_eq!(learner.ensemble_size(), 3);
    let (p, a) = (layout.proprio_len, layout.action_len);
    let data: Vec<(Vec<f64>, Vec<f64>)> = (0..3).map(|k| (vec![0.01 * k as f64; 3 * p], vec![0.1 * k as f64; 2 * a])).collect();
    let batches: Vec<ModelBatch> = data.iter().map(|(s, ac)| ModelBatch { states: vec![s.as_slice()], actions: vec![ac.as_slice()], steps: 3 }).collect();
    learner.step_ensemble(&batches.iter().collect::<Vec<_>>()).unwrap();
    let mut map = HashMap::new();
    learner.save_into("model", &mut map).unwrap();
    let back = ModelLearner::load(&body, false, &config, "model", &map).unwrap();
    assert_eq!(back.ensemble_size(), 3);
    let s = t(&vec![0.05; p], p);
    let act = t(&vec![0.3; a], a);
    for (x, y) in learner.members().zip(back.members()) {
        assert!(y.is_stochastic());
        assert_eq!(tensor_to_rows(&x.step(&s, &act).unwrap()).unwrap(), tensor_to_rows(&y.step(&s, &act).unwrap()).unwrap());
    }
    let outs: Vec<Vec<f64>> = learner.members().map(|m| tensor_to_rows(&m.step(&s, &act).unwrap()).unwrap()).collect();
    assert_ne!(outs[0], outs[1], "members start apart");
}
