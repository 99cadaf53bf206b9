//! Learning: replay and its rate limit, the MPO(+BC) learner with a
//! distributional Retrace critic, and the task-agnostic proposal's BC
//! (acme's split: config / learning / acting / replay; the loop that joins
//! them is the runner's training run, networks live in `nets`).

pub mod acting;
pub mod checkpoint;
pub mod curve;
pub mod learner;
pub mod metrics;
pub mod model_learner;
pub mod mpo;
pub mod optim;
pub mod rate_limiter;
pub mod replay;
pub mod retrace;
pub mod rng_state;
pub mod transfer;
pub mod two_hot;

pub use acting::{PlanningActor, PlanningConfig, PLANNED_LOG_PROB};
pub use crate::job::LearnerConfig;
pub use learner::{Dims, Learner, LearnerMetrics, Losses};
pub use metrics::{LearnerMeans, LearnerMetric};
pub use model_learner::{ModelBatch, ModelConfig, ModelLearner, ModelMetrics, ProprioSequences, proprio_rows};
pub use rate_limiter::RateLimiter;
pub use crate::job::{ModelTransfer, TransferSpec};
pub use replay::{Batch, Replay, SequenceShape, SequenceWriter, Transition};
