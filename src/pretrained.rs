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
    let dir = pretrained_dir(column);
    let parts: Vec<(String, PathBuf)> = manifests.iter().map(|m| (m.to_string(), dir.join(m))).collect();
    identity_of(&parts)
}

/// [`identity`] of manifests anywhere: each `(label, path)` as
/// `label=config_hash@git_rev`.
pub fn identity_of(parts: &[(String, PathBuf)]) -> Option<String> {
    if parts.is_empty() {
        return None;
    }
    let parts: Vec<String> = parts
        .iter()
        .map(|(label, path)| {
            let text = std::fs::read_to_string(path).ok();
            let json: Option<serde_json::Value> = text.and_then(|t| serde_json::from_str(&t).ok());
            let field = |k: &str| json.as_ref().and_then(|j| j.get(k)).and_then(|v| v.as_str()).unwrap_or("missing").to_string();
            format!("{label}={}@{}", field("config_hash"), field("git_rev"))
        })
        .collect();
    Some(parts.join(","))
}

/// `$MBRL_AGGREGATED_DIR/<column>`, else `assets/aggregated/<column>`: the
/// column's pre-trained model refit on its planner's own episodes (`mbrl
/// aggregate`).
pub fn aggregated_dir(column: &str) -> PathBuf {
    std::env::var_os("MBRL_AGGREGATED_DIR").map(PathBuf::from).unwrap_or_else(|| crate::asset_dir().join("aggregated")).join(column)
}

/// The fix for a pre-trained file that cannot be used: the committed copy, or a new one.
pub fn fix(path: &std::path::Path) -> String {
    format!("fix: restore it with `git checkout -- {}`, or rerun `make pretrain`", path.display())
}

/// Checks the weights file at `path` against the SHA-256 its manifest's
/// `sha256` holds under its file name: a flipped byte of a tensor loads,
/// as another number. Manifests written before they held sums hold none,
/// and their weights load unchecked.
pub fn check_weights(path: &std::path::Path, sums: &std::collections::BTreeMap<String, String>) -> Result<(), crate::Error> {
    let name = path.file_name().unwrap_or_default().to_string_lossy();
    let Some(expected) = sums.get(name.as_ref()) else { return Ok(()) };
    let actual = crate::files::file_sha256(path).map_err(|e| crate::Error::Job(format!("{}: {e} ({})", path.display(), fix(path))))?;
    if &actual != expected {
        return Err(crate::Error::Job(format!("{}: damaged: its SHA-256 is not the manifest's `sha256.{name}` ({})", path.display(), fix(path))));
    }
    Ok(())
}

/// The `sha256` a manifest records for the weights files `names` in `dir`.
pub fn weights_sums(dir: &std::path::Path, names: &[&str]) -> Result<std::collections::BTreeMap<String, String>, crate::Error> {
    names
        .iter()
        .map(|n| {
            let sum = crate::files::file_sha256(&dir.join(n)).map_err(|e| crate::Error::Results(format!("{}: {e}", dir.join(n).display())))?;
            Ok((n.to_string(), sum))
        })
        .collect()
}

/// A manifest `make pretrain` wrote, parsed; a missing or unreadable one is
/// an error naming the file and the fix.
pub fn read_manifest<T: serde::de::DeserializeOwned>(path: &std::path::Path) -> Result<T, crate::Error> {
    let text = std::fs::read_to_string(path)
        .map_err(|e| crate::Error::Job(format!("{}: {e} (fix: run `make pretrain`, or restore the committed assets/pretrained/)", path.display())))?;
    serde_json::from_str(&text).map_err(|e| crate::Error::Job(format!("{}: {e} ({})", path.display(), fix(path))))
}
