//! What makes a results file trustworthy, and what happens when one is not:
//! checksums written inside the files, writes that leave the previous file
//! whole when they fail, bad files moved aside (never deleted), and the
//! temporary files of killed writers cleared away.
//!
//! A Parquet file's checksum is the SHA-256 of its table written as CSV (the
//! bytes of its CSV sibling), kept in the file's key-value metadata. It is a
//! checksum of the content, not of the encoding: a flipped byte in a data
//! page that still decodes, to other numbers, changes the CSV and is caught.

use std::collections::HashSet;
use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::time::Duration;

use polars::prelude::*;

pub(crate) use crate::files::{set_aside, set_aside_note, sha256_hex, Fault};
use crate::Error;

/// Key-value metadata keys. Two, so that one damaged byte cannot make a
/// checksummed file look like one written before checksums (no key at all).
const SUM_KEY: &str = "mbrl.content_sha256";
const SCHEME_KEY: &str = "mbrl.checksum";
const SCHEME: &str = "sha256 of the table as CSV";

/// The table as the CSV sibling holds it: the checksummed bytes.
pub(super) fn csv_bytes(df: &mut DataFrame) -> PolarsResult<Vec<u8>> {
    let mut out = vec![];
    CsvWriter::new(&mut out).n_threads(1).finish(df)?;
    Ok(out)
}

pub(super) fn checksum_metadata(sum: &str) -> KeyValueMetadata {
    KeyValueMetadata::from_static(vec![(SUM_KEY.into(), sum.into()), (SCHEME_KEY.into(), SCHEME.into())])
}

/// The table in the Parquet file at `path`, checked against its checksum;
/// `None` when there is no file. A file written before checksums has none
/// and is read as it is. polars' decoder can panic on damaged input: a
/// panic is damage too, never the run's end.
pub(super) fn read_checked(path: &Path) -> Result<Option<DataFrame>, Fault> {
    let file = match std::fs::File::open(path) {
        Ok(f) => f,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(None),
        Err(e) => return Err(Fault::Refused(Error::Results(format!("{}: {e}", path.display())))),
    };
    let decoded = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| -> PolarsResult<_> {
        let mut reader = ParquetReader::new(file);
        let kv = reader.get_metadata()?.key_value_metadata().clone().unwrap_or_default();
        let value = |k: &str| kv.iter().find(|e| e.key == k).and_then(|e| e.value.clone());
        let (sum, scheme) = (value(SUM_KEY), value(SCHEME_KEY));
        Ok((reader.read_parallel(ParallelStrategy::None).finish()?, sum, scheme))
    }));
    let (mut df, sum, scheme) = match decoded {
        Ok(Ok(parts)) => parts,
        Ok(Err(e)) => return Err(Fault::Damaged(format!("not a readable Parquet file ({e})"))),
        Err(_) => return Err(Fault::Damaged("not a readable Parquet file (the decoder failed)".into())),
    };
    match (sum, scheme) {
        (None, None) => Ok(Some(df)),
        (Some(sum), Some(_)) => {
            let actual = csv_bytes(&mut df).map(|b| sha256_hex(&b)).map_err(|e| Fault::Damaged(e.to_string()))?;
            if actual == sum {
                Ok(Some(df))
            } else {
                Err(Fault::Damaged(format!("its content does not match the checksum in its metadata (`{SUM_KEY}`)")))
            }
        }
        _ => Err(Fault::Damaged(format!("its metadata has one of `{SUM_KEY}` and `{SCHEME_KEY}` but not the other"))),
    }
}

/// Writes `target` through a temporary file of this writer's own
/// (`<target>.<pid>-<n>.tmp`) renamed over it: a failed write (a full disk)
/// removes its temporary file and leaves the previous `target` whole.
pub(super) fn write_atomically(target: &Path, write: impl FnOnce(&mut std::fs::File) -> Result<(), String>) -> Result<(), Error> {
    static WRITES: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(0);
    let n = WRITES.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    let ext = target.extension().unwrap_or_default().to_string_lossy().to_string();
    let tmp = target.with_extension(format!("{ext}.{}-{n}.tmp", std::process::id()));
    let written = std::fs::File::create(&tmp).map_err(|e| e.to_string()).and_then(|mut file| {
        write(&mut file)?;
        // Where a full disk shows only at the flush to the device (NFS,
        // quotas, delayed allocation), it shows here, before the rename.
        file.sync_all().map_err(|e| e.to_string())
    });
    // A kill here leaves the temporary file whole and the target as it was
    // (between a CSV's rename and its Parquet's: the CSV one write ahead).
    crate::fault::point(crate::fault::Phase::ResultsFile);
    let done = written.and_then(|_| std::fs::rename(&tmp, target).map_err(|e| e.to_string()));
    done.map_err(|e| {
        let _ = std::fs::remove_file(&tmp);
        Error::Results(format!(
            "{}: {e} (writing through {}; the previous file, if any, is unchanged; fix: free disk space and rerun)",
            target.display(),
            tmp.display()
        ))
    })
}

/// How old a dead writer's temporary file must be before it is removed. A
/// results folder on a cluster's shared disk is written from several hosts,
/// where a process id names another host's process: a write in progress
/// there is seconds old, never this old.
const STALE_AFTER: Duration = Duration::from_secs(15 * 60);

/// Removes, once per folder and process, the temporary files
/// (`*.<pid>.tmp`, `*.<pid>-<n>.tmp`) that killed writers left in `dir`:
/// those whose process is gone from this host and that are old.
pub(super) fn sweep_stale_once(dir: &Path) {
    static SWEPT: Mutex<Option<HashSet<PathBuf>>> = Mutex::new(None);
    {
        let mut swept = SWEPT.lock().unwrap_or_else(|p| p.into_inner());
        if !swept.get_or_insert_with(HashSet::new).insert(dir.to_path_buf()) {
            return;
        }
    }
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    for path in entries.filter_map(|e| e.ok().map(|e| e.path())) {
        let Some(pid) = writer_pid(&path) else {
            continue;
        };
        let old = std::fs::metadata(&path).and_then(|m| m.modified()).ok().and_then(|t| t.elapsed().ok()).is_some_and(|age| age > STALE_AFTER);
        if old && !Path::new(&format!("/proc/{pid}")).exists() && pid != std::process::id() {
            let _ = std::fs::remove_file(&path);
        }
    }
}

/// The writer's process id in a temporary file's name, if it is one.
fn writer_pid(path: &Path) -> Option<u32> {
    let name = path.file_name()?.to_str()?.strip_suffix(".tmp")?;
    let last = name.rsplit('.').next()?;
    last.split('-').next()?.parse().ok()
}
