//! Learning: replay and its rate limit, the MPO(+BC) learner with a
//! distributional Retrace critic, and the task-agnostic proposal's BC
//! (acme's split: config / learning / replay; acting lives in the runner's
//! training loop, networks in `nets`).

pub mod checkpoint;
pub mod config;
pub mod learner;
pub mod model_learner;
pub mod mpo;
pub mod optim;
pub mod rate_limiter;
pub mod replay;
pub mod retrace;
pub mod rng_state;
pub mod two_hot;

pub use config::LearnerConfig;
pub use learner::{Dims, Learner, LearnerMetrics};
pub use model_learner::{ModelBatch, ModelConfig, ModelLearner, ModelMetrics};
pub use rate_limiter::RateLimiter;
pub use replay::{Batch, Replay, SequenceShape, SequenceWriter, Transition};
