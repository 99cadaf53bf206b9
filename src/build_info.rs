//! What built this binary, below every layer that records it.

/// The git revision this binary was built from (`-dirty` with uncommitted changes).
pub const GIT_REV: &str = env!("MBRL_GIT_REV");
