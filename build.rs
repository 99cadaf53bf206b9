//! Embeds the MuJoCo library folder as an rpath, so binaries and tests find
//! `libmujoco.so` without the user setting `LD_LIBRARY_PATH`, and the git
//! revision the binary was built from, which every result row carries, and
//! the candle and rustc versions, which every run record names.
use std::process::Command;

fn main() {
    println!("cargo::rerun-if-env-changed=MUJOCO_DYNAMIC_LINK_DIR");
    if let Ok(dir) = std::env::var("MUJOCO_DYNAMIC_LINK_DIR") {
        println!("cargo::rustc-link-arg=-Wl,-rpath,{dir}");
    }
    // `.git/logs/HEAD` changes with every commit, checkout and reset; `src`
    // with every edit of the code, so that the `-dirty` mark follows the
    // sources (edits to `experiments/` or `assets/` alone do not rerun it).
    for path in [".git/HEAD", ".git/index", ".git/refs", ".git/logs/HEAD", "src"] {
        if std::path::Path::new(path).exists() {
            println!("cargo::rerun-if-changed={path}");
        }
    }
    let git = |args: &[&str]| {
        Command::new("git").args(args).output().ok().filter(|o| o.status.success()).map(|o| String::from_utf8_lossy(&o.stdout).trim().to_string())
    };
    let rev = git(&["rev-parse", "--short=12", "HEAD"]).unwrap_or_else(|| "unknown".into());
    // Results are products, not sources: a job writing its committed files
    // while the binary builds does not make the build dirty.
    let dirty = git(&["status", "--porcelain", "--untracked-files=no", "--", ".", ":(exclude)results"]).is_some_and(|s| !s.is_empty());
    println!("cargo::rustc-env=MBRL_GIT_REV={rev}{}", if dirty { "-dirty" } else { "" });
    // Run records name the candle and rustc that built the binary.
    println!("cargo::rerun-if-changed=Cargo.lock");
    let lock = std::fs::read_to_string("Cargo.lock").unwrap_or_default();
    let candle = lock.split("[[package]]").find(|p| p.contains("name = \"candle-core\"\n")).and_then(|p| p.lines().find_map(|l| l.strip_prefix("version = "))).map(|v| v.trim_matches('"').to_string());
    println!("cargo::rustc-env=MBRL_CANDLE_VERSION={}", candle.unwrap_or_else(|| "unknown".into()));
    let rustc = std::env::var("RUSTC").unwrap_or_else(|_| "rustc".into());
    let version = Command::new(rustc).arg("--version").output().ok().map(|o| String::from_utf8_lossy(&o.stdout).trim().to_string());
    println!("cargo::rustc-env=MBRL_RUSTC_VERSION={}", version.unwrap_or_else(|| "unknown".into()));
}
