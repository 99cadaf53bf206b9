//! Where the pre-trained proposal and model of a Table 1 column live
//! (`make pretrain`'s output), and what identifies them: a job planning with
//! them has this identity in its id, so retrained assets make their jobs
//! new jobs instead of reusing results measured with the old ones.

use std::path::PathBuf;

/// `$MBRL_PRETRAINED_DIR/<column>`, else `assets/pretrained/<column>`.
pub fn pretrained_dir(column: &str) -> PathBuf {
    std::env::var_os("MBRL_PRETRAINED_DIR").map(PathBuf::from).unwrap_or_else(|| crate::asset_dir().join("pretrained")).join(column)
}

/// `manifest.json` (the proposal's and policy's) and `model.json` (the learned model's).
pub const PROPOSAL_MANIFEST: &str = "manifest.json";
pub const MODEL_MANIFEST: &str = "model.json";

/// The identity of the assets a job uses: each named manifest's
/// `config_hash` and, where it has one, `git_rev`; `missing` for a manifest
/// that is not there (the job then fails with the loader's own message).
pub fn identity(column: &str, manifests: &[&str]) -> Option<String> {
    if manifests.is_empty() {
        return None;
    }
    let dir = pretrained_dir(column);
    let parts: Vec<String> = manifests
        .iter()
        .map(|m| {
            let text = std::fs::read_to_string(dir.join(m)).ok();
            let json: Option<serde_json::Value> = text.and_then(|t| serde_json::from_str(&t).ok());
            let field = |k: &str| json.as_ref().and_then(|j| j.get(k)).and_then(|v| v.as_str()).unwrap_or("missing").to_string();
            format!("{m}={}@{}", field("config_hash"), field("git_rev"))
        })
        .collect();
    Some(parts.join(","))
}

/// A manifest `make pretrain` wrote, parsed; a missing or unreadable one is
/// an error naming the file and the fix.
pub fn read_manifest<T: serde::de::DeserializeOwned>(path: &std::path::Path) -> Result<T, crate::Error> {
    let text = std::fs::read_to_string(path)
        .map_err(|e| crate::Error::Job(format!("{}: {e} (fix: run `make pretrain`, or restore the committed assets/pretrained/)", path.display())))?;
    serde_json::from_str(&text).map_err(|e| crate::Error::Job(format!("{}: {e} (fix: run `make pretrain` to rewrite it)", path.display())))
}
