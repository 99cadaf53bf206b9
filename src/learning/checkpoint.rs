//! A checkpoint is a folder: `tensors.safetensors` (every network, target,
//! dual, optimiser moment, and replay's contents when kept) and `state.json`
//! (counters, RNG positions, anything else serialisable). It is written
//! beside the old one and swapped in by renames, so a run killed at any
//! point finds either the old or the new checkpoint, whole.

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use candle_core::Tensor;
use serde::{de::DeserializeOwned, Serialize};

use crate::nets::DEVICE;
use crate::Error;

/// A counter as a checkpoint tensor: two u32 halves (safetensors through
/// candle has no u64).
pub fn u64_tensor(v: u64) -> candle_core::Result<Tensor> {
    Tensor::from_slice(&[(v & 0xffff_ffff) as u32, (v >> 32) as u32], 2, &DEVICE)
}

/// The counter [`u64_tensor`] wrote under `key`.
pub fn read_u64(map: &HashMap<String, Tensor>, key: &str) -> candle_core::Result<u64> {
    let t = map.get(key).ok_or_else(|| candle_core::Error::Msg(format!("checkpoint has no `{key}`")))?;
    let halves = t.to_vec1::<u32>()?;
    Ok(halves[0] as u64 | (halves[1] as u64) << 32)
}

const TENSORS: &str = "tensors.safetensors";
const STATE: &str = "state.json";

fn sibling(dir: &Path, suffix: &str) -> PathBuf {
    let mut name = dir.file_name().unwrap_or_default().to_os_string();
    name.push(suffix);
    dir.with_file_name(name)
}

fn io(dir: &Path, what: &str, e: impl std::fmt::Display) -> Error {
    Error::Results(format!("checkpoint {}: {what}: {e}", dir.display()))
}

pub fn save(dir: &Path, tensors: &HashMap<String, Tensor>, state: &impl Serialize) -> Result<(), Error> {
    let tmp = sibling(dir, ".tmp");
    let old = sibling(dir, ".old");
    let _ = std::fs::remove_dir_all(&tmp);
    std::fs::create_dir_all(&tmp).map_err(|e| io(&tmp, "create", e))?;
    candle_core::safetensors::save(tensors, tmp.join(TENSORS)).map_err(|e| io(&tmp, "write tensors", e))?;
    let json = serde_json::to_string_pretty(state).map_err(|e| io(&tmp, "serialise state", e))?;
    std::fs::write(tmp.join(STATE), json).map_err(|e| io(&tmp, "write state", e))?;
    crate::fault::point(crate::fault::Phase::Checkpoint);
    let _ = std::fs::remove_dir_all(&old);
    if dir.exists() {
        std::fs::rename(dir, &old).map_err(|e| io(dir, "move aside", e))?;
    }
    crate::fault::point(crate::fault::Phase::Checkpoint);
    std::fs::rename(&tmp, dir).map_err(|e| io(dir, "swap in", e))?;
    let _ = std::fs::remove_dir_all(&old);
    Ok(())
}

/// The checkpoint at `dir` (or the previous one, if a swap was cut short), if any.
pub fn load<S: DeserializeOwned>(dir: &Path) -> Result<Option<(HashMap<String, Tensor>, S)>, Error> {
    let old = sibling(dir, ".old");
    let dir = if dir.join(STATE).exists() {
        dir.to_path_buf()
    } else if old.join(STATE).exists() {
        old
    } else {
        return Ok(None);
    };
    let tensors = candle_core::safetensors::load(dir.join(TENSORS), &DEVICE).map_err(|e| io(&dir, "read tensors", e))?;
    let text = std::fs::read_to_string(dir.join(STATE)).map_err(|e| io(&dir, "read state", e))?;
    let state = serde_json::from_str(&text).map_err(|e| io(&dir, "parse state.json (delete the folder to start over)", e))?;
    Ok(Some((tensors, state)))
}
