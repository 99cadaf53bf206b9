//! Files, below every layer that stores one: the SHA-256 of bytes and of a
//! file, a bad file moved aside (never deleted) and the note that says so,
//! and why a stored file could not be used. The results store, checkpoints
//! and the pre-trained assets all check and set aside their files this way.

use std::path::{Path, PathBuf};
use std::time::SystemTime;

use sha2::{Digest, Sha256};

use crate::Error;

/// Why a stored file could not be used.
pub(crate) enum Fault {
    /// The file could not be read (permissions, a failing disk), or is whole
    /// but not this build's to read: an error, and the file stays where it is.
    Refused(Error),
    /// The file was read and is not what its writer wrote: it is set aside.
    Damaged(String),
}

impl Fault {
    /// The error a reader that does not set files aside reports.
    pub(crate) fn into_error(self, path: &Path) -> Error {
        match self {
            Fault::Refused(e) => e,
            Fault::Damaged(why) => Error::Results(format!(
                "{}: damaged: {why} (fix: `mbrl run` on its entry moves the file aside and reruns its job; or move it aside yourself and rerun what wrote it)",
                path.display()
            )),
        }
    }
}

pub(crate) fn sha256_hex(bytes: &[u8]) -> String {
    Sha256::digest(bytes).iter().map(|b| format!("{b:02x}")).collect()
}

/// The SHA-256 of the file at `path`.
pub(crate) fn file_sha256(path: &Path) -> std::io::Result<String> {
    Ok(sha256_hex(&std::fs::read(path)?))
}

/// Moves a bad file or folder aside, beside itself as
/// `<name>.corrupt-<unix time>`: kept for a look, out of the readers' way.
/// Returns the new path.
pub(crate) fn set_aside(path: &Path) -> Result<PathBuf, Error> {
    let secs = SystemTime::now().duration_since(SystemTime::UNIX_EPOCH).map_or(0, |d| d.as_secs());
    let name = path.file_name().unwrap_or_default().to_string_lossy().to_string();
    let mut aside = path.with_file_name(format!("{name}.corrupt-{secs}"));
    for n in 1.. {
        if !aside.exists() {
            break;
        }
        aside = path.with_file_name(format!("{name}.corrupt-{secs}-{n}"));
    }
    std::fs::rename(path, &aside).map_err(|e| {
        Error::Results(format!("{}: could not set the damaged file aside as {}: {e} (fix: move it away by hand)", path.display(), aside.display()))
    })?;
    Ok(aside)
}

/// What a reader says of a file it set aside.
pub(crate) fn set_aside_note(path: &Path, aside: &Path, why: &str) -> String {
    format!("set aside {} as {} ({why})", path.display(), aside.file_name().unwrap_or_default().to_string_lossy())
}
