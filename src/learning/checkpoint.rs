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
use crate::files::{file_sha256, set_aside, set_aside_note, sha256_hex, Fault};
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
/// The SHA-256 of the other two files, by name: a flipped byte in a tensor
/// decodes to another number, and one in state.json can still parse.
/// Written in the same folder, so the swap that brings in the checkpoint
/// brings in its checksums. A checkpoint without the file (written before
/// it existed) is read unchecked.
const CHECKSUMS: &str = "checksums.json";

fn sibling(dir: &Path, suffix: &str) -> PathBuf {
    let mut name = dir.file_name().unwrap_or_default().to_os_string();
    name.push(suffix);
    dir.with_file_name(name)
}

fn io(dir: &Path, what: &str, e: impl std::fmt::Display) -> Error {
    Error::Results(format!("checkpoint {}: {what}: {e}", dir.display()))
}

/// Writes the checkpoint beside the old one and swaps it in. A failed write
/// (a full disk) removes the new folder and leaves the old checkpoint whole.
pub fn save(dir: &Path, tensors: &HashMap<String, Tensor>, state: &impl Serialize) -> Result<(), Error> {
    let tmp = sibling(dir, ".tmp");
    let old = sibling(dir, ".old");
    let _ = std::fs::remove_dir_all(&tmp);
    write_folder(&tmp, tensors, state).inspect_err(|_| {
        let _ = std::fs::remove_dir_all(&tmp);
    })?;
    crate::fault::point(crate::fault::Phase::Checkpoint);
    // `.old` goes only when a whole `dir` replaces it: where an earlier swap
    // was cut short, `.old` is the only checkpoint until `tmp` is swapped in.
    if dir.exists() {
        let _ = std::fs::remove_dir_all(&old);
        std::fs::rename(dir, &old).map_err(|e| io(dir, "move aside", e))?;
    }
    crate::fault::point(crate::fault::Phase::Checkpoint);
    std::fs::rename(&tmp, dir).map_err(|e| io(dir, "swap in", e))?;
    let _ = std::fs::remove_dir_all(&old);
    Ok(())
}

fn write_folder(tmp: &Path, tensors: &HashMap<String, Tensor>, state: &impl Serialize) -> Result<(), Error> {
    std::fs::create_dir_all(tmp).map_err(|e| io(tmp, "create", e))?;
    candle_core::safetensors::save(tensors, tmp.join(TENSORS)).map_err(|e| io(tmp, "write tensors", e))?;
    let json = serde_json::to_string_pretty(state).map_err(|e| io(tmp, "serialise state", e))?;
    std::fs::write(tmp.join(STATE), &json).map_err(|e| io(tmp, "write state", e))?;
    // The tensors' sum from the bytes on disk: what the next load reads.
    let tensors_sum = file_sha256(&tmp.join(TENSORS)).map_err(|e| io(tmp, "read tensors back", e))?;
    let sums = serde_json::json!({ TENSORS: tensors_sum, STATE: sha256_hex(json.as_bytes()) });
    std::fs::write(tmp.join(CHECKSUMS), sums.to_string()).map_err(|e| io(tmp, "write checksums", e))?;
    // A full disk that shows only at the flush to the device shows here, before the swap.
    for name in [TENSORS, STATE, CHECKSUMS] {
        std::fs::File::open(tmp.join(name)).and_then(|f| f.sync_all()).map_err(|e| io(tmp, &format!("flush {name}"), e))?;
    }
    Ok(())
}

/// The checkpoint at `dir` (or the previous one, if a swap was cut short), if any.
pub fn load<S: DeserializeOwned>(dir: &Path) -> Result<Option<(HashMap<String, Tensor>, S)>, Error> {
    let Some(found) = find(dir) else { return Ok(None) };
    read(&found).map(Some).map_err(|f| f.into_error(&found))
}

/// [`load`] for a run about to resume: a damaged checkpoint is moved aside
/// (`<id>.corrupt-<unix time>`, never deleted), said so on stderr, and the
/// run starts over as if it had none.
pub fn load_or_set_aside<S: DeserializeOwned>(dir: &Path) -> Result<Option<(HashMap<String, Tensor>, S)>, Error> {
    let Some(found) = find(dir) else { return Ok(None) };
    match read(&found) {
        Ok(checkpoint) => Ok(Some(checkpoint)),
        Err(Fault::Refused(e)) => Err(e),
        Err(Fault::Damaged(why)) => {
            let aside = set_aside(&found)?;
            eprintln!("{}; the run starts over", set_aside_note(&found, &aside, &why));
            Ok(None)
        }
    }
}

fn find(dir: &Path) -> Option<PathBuf> {
    let old = sibling(dir, ".old");
    [dir.to_path_buf(), old].into_iter().find(|d| d.join(STATE).exists())
}

/// A checkpoint folder's contents, checked against its checksums where it has them.
fn read<S: DeserializeOwned>(dir: &Path) -> Result<(HashMap<String, Tensor>, S), Fault> {
    let damaged = |what: &str, e: &dyn std::fmt::Display| Fault::Damaged(format!("{what}: {e}"));
    let state_bytes = std::fs::read(dir.join(STATE)).map_err(|e| damaged(STATE, &e))?;
    let checked = match std::fs::read(dir.join(CHECKSUMS)) {
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => false,
        Err(e) => return Err(damaged(CHECKSUMS, &e)),
        Ok(text) => {
            let sums: HashMap<String, String> = serde_json::from_slice(&text).map_err(|e| damaged(CHECKSUMS, &e))?;
            let tensors_sum = file_sha256(&dir.join(TENSORS)).map_err(|e| damaged(TENSORS, &e))?;
            for (file, actual) in [(TENSORS, tensors_sum), (STATE, sha256_hex(&state_bytes))] {
                if sums.get(file) != Some(&actual) {
                    return Err(Fault::Damaged(format!("{file} does not match its checksum in {CHECKSUMS}")));
                }
            }
            true
        }
    };
    let tensors = candle_core::safetensors::load(dir.join(TENSORS), &DEVICE).map_err(|e| damaged(TENSORS, &e))?;
    match serde_json::from_slice(&state_bytes) {
        Ok(state) => Ok((tensors, state)),
        // Whole, by its checksum, yet not this build's state: another version wrote it.
        Err(e) if checked => Err(Fault::Refused(io(dir, "parse state.json", format!("{e} (the file is whole: another version of the harness wrote it; fix: resume with that version, or move the folder aside to start the job over)")))),
        Err(e) => Err(damaged(STATE, &e)),
    }
}
