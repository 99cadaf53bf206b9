//! Which path the process's matrix products take. gemm (candle's CPU
//! products) picks its kernel from the CPU (AVX-512 where it has it, else
//! AVX2 with FMA) and its blocking from the cache sizes the kernel reports:
//! the blocking's `kc` is where a product's sums over the inner dimension
//! are split and added back, so two CPUs round a learner's weight
//! gradients (inner dimension the batch, 2,560 rows) differently, and a
//! learning curve drifts apart within a few hundred updates.
//!
//! [`GemmPath::Portable`] fixes both: the AVX2/FMA kernels and gemm's own
//! default L1 (the only cache size the sums' split depends on), on every
//! x86-64 CPU with AVX2 and FMA, so the same job gives the same curve and
//! checkpoint on any of them.
//! [`GemmPath::Native`] is gemm's own choice. The hooks are a small patch to
//! gemm-common (`vendor/gemm-common/PATCH.md`), which takes the portable
//! path unless told otherwise. Set once, before the first product: gemm
//! fixes its choice there for the process.

use serde::{Deserialize, Serialize};

use crate::Error;

/// Makes gemm take these cache sizes as detected, as another CPU's
/// (`<L1 bytes>:<ways>,<L2 bytes>:<ways>,<L3 bytes>:<ways>`): what a test
/// needs to show that the native path's numbers follow them, and the
/// portable path's do not.
pub const SIMULATED_CACHE_VAR: &str = "MBRL_GEMM_SIMULATED_CACHE";
/// `off`: the native path as on a CPU without AVX-512.
pub const SIMULATED_AVX512_VAR: &str = "MBRL_GEMM_SIMULATED_AVX512";

#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "snake_case")]
pub enum GemmPath {
    /// gemm's choice for this CPU: its fastest kernel and its cache sizes
    /// (AVX-512 where the CPU has it); results record it (`+gemm-native`).
    Native,
    /// The AVX2/FMA kernels and gemm's default L1: the same numbers on any
    /// x86-64 CPU with AVX2 and FMA. The default, for CI and the claims.
    #[default]
    Portable,
}

impl GemmPath {
    pub fn name(self) -> &'static str {
        match self {
            GemmPath::Native => "native",
            GemmPath::Portable => "portable",
        }
    }

    /// Makes this the process's path. An error if a product ran before
    /// (gemm has fixed its choice), or if a simulated CPU's variable does not parse.
    pub fn apply(self) -> Result<(), Error> {
        let detected = simulated_cache()?.or_else(gemm_common::cache::detected_cache_info);
        let (avx512, cache) = match self {
            // The L1 is gemm's default, from which alone the depth at which
            // a product's sums split is computed; the L2 and L3 only tile
            // the output, and keep their detected sizes for speed.
            GemmPath::Portable => (false, gemm_common::cache::portable_cache_info(detected)),
            GemmPath::Native => (std::env::var(SIMULATED_AVX512_VAR).map_or(true, |v| v != "off"), detected.unwrap_or_else(gemm_common::cache::default_cache_info)),
        };
        if APPLIED.get().is_some_and(|p| *p != self) {
            return Err(Error::Device(format!("the gemm path was set to `{}` already (fix: set it once, at the start of the process)", current().name())));
        }
        if gemm_common::kernel_chosen() || !gemm_common::cache::set_cache_info(Some(cache)) {
            return Err(Error::Device(format!("the gemm path `{}` was set after the first matrix product (fix: set it at the start of the process)", self.name())));
        }
        gemm_common::set_avx512_allowed(avx512);
        let _ = APPLIED.set(self);
        Ok(())
    }
}

static APPLIED: std::sync::OnceLock<GemmPath> = std::sync::OnceLock::new();

/// The process's path: the one applied, else the portable one, which the
/// vendored gemm-common takes unless told otherwise (the library's own
/// tests, a program that applies none). Run records keep it, beside the threads.
pub fn current() -> GemmPath {
    APPLIED.get().copied().unwrap_or_default()
}

/// The path that results of `revision` (a [`results_rev`]) were computed on.
pub fn path_of_revision(revision: &str) -> GemmPath {
    if revision.ends_with(&format!("+gemm-{}", GemmPath::Native.name())) {
        GemmPath::Native
    } else {
        GemmPath::Portable
    }
}

/// The revision results record as the build that made them: the git
/// revision, and `+gemm-native` where the products took the native path
/// (not the default), so that `check --strict` refuses verdicts that mix
/// the two paths' numbers as it refuses two builds'.
pub fn results_rev() -> &'static str {
    static REV: std::sync::OnceLock<String> = std::sync::OnceLock::new();
    REV.get_or_init(|| match current() {
        p if p == GemmPath::default() => crate::build_info::GIT_REV.to_string(),
        p => format!("{}+gemm-{}", crate::build_info::GIT_REV, p.name()),
    })
}

/// The cache sizes gemm is to take as detected, as [`SIMULATED_CACHE_VAR`] gives them, if set.
fn simulated_cache() -> Result<Option<[gemm_common::cache::CacheInfo; 3]>, Error> {
    let Ok(text) = std::env::var(SIMULATED_CACHE_VAR) else { return Ok(None) };
    let bad = || Error::Device(format!("{SIMULATED_CACHE_VAR}=`{text}`: not `<L1 bytes>:<ways>,<L2 bytes>:<ways>,<L3 bytes>:<ways>` (fix: e.g. 32768:8,1048576:16,33554432:16)"));
    let levels: Vec<gemm_common::cache::CacheInfo> = text
        .split(',')
        .map(|level| {
            let (bytes, ways) = level.split_once(':').ok_or_else(bad)?;
            let (cache_bytes, associativity) = (bytes.trim().parse().map_err(|_| bad())?, ways.trim().parse().map_err(|_| bad())?);
            Ok(gemm_common::cache::CacheInfo { associativity, cache_bytes, cache_line_bytes: 64 })
        })
        .collect::<Result<_, Error>>()?;
    levels.try_into().map(Some).map_err(|_| bad())
}
