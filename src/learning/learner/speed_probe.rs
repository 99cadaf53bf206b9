use super::*;
use crate::learning::replay::{Replay, SequenceShape};
use rand::Rng;
use std::time::Instant;

#[test]
#[ignore]
fn probe() {
    let dims = Dims { obs: 102, proprio: 90, actions: 8 };
    for (name, cfg) in [
        ("small", LearnerConfig { policy_hidden: vec![128, 128], critic_hidden: vec![128, 128], proposal_hidden: vec![128, 128], batch: 32, action_samples: 10, ..LearnerConfig::default() }),
        ("mid", LearnerConfig { policy_hidden: vec![256, 256], critic_hidden: vec![256, 256], proposal_hidden: vec![256, 256], batch: 64, action_samples: 20, ..LearnerConfig::default() }),
        ("paper", LearnerConfig::default()),
    ] {
        let t = cfg.sequence;
        let mut replay = Replay::new(SequenceShape { steps: t, obs: dims.obs, actions: dims.actions }, 100);
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        for _ in 0..50 {
            let mut u = |n: usize| (0..n).map(|_| rng.random_range(-1.0f32..1.0)).collect::<Vec<f32>>();
            let seq = Batch::whole(u((t + 1) * dims.obs), u(t * dims.actions), u(t), vec![1.0; t], vec![-1.0; t]);
            replay.insert(&seq);
        }
        let mut l = Learner::new(cfg.clone(), dims, 1).unwrap();
        let b = replay.sample(cfg.batch, &mut rng).unwrap();
        l.step(&b).unwrap();
        let start = Instant::now();
        let mut n = 0;
        while start.elapsed().as_secs_f64() < 5.0 {
            l.step(&b).unwrap();
            n += 1;
        }
        eprintln!("{name}: {:.1} steps/s", n as f64 / start.elapsed().as_secs_f64());
    }
}
