//! Advisory locks in `<entry>/locks/`: one per job, held while a runner
//! runs it, so two runners on one entry without shards split its jobs
//! instead of running each twice; and one per combined episode file, under
//! which a runner merges every job's file into it.
//!
//! The locks are the kernel's (`flock`), so a runner killed with its locks
//! held loses them with its process: a stale lock is taken over by the next
//! runner that asks. The file holds the holder's pid and host, for people
//! reading a busy entry. Lock files stay in place after use: removing one
//! would let a second runner lock the removed file while a third creates
//! a new one. On a cluster's shared file system the locks hold across
//! nodes where it supports `flock` (NFS does, through byte-range locks;
//! Lustre needs its `flock` mount option).

use std::fs::{File, OpenOptions, TryLockError};
use std::io::{Read, Seek, Write};
use std::path::{Path, PathBuf};

use super::{io_err, Store};
use crate::Error;

const LOCKS_FOLDER: &str = "locks";

/// A held lock, released when dropped (or when its process dies).
#[derive(Debug)]
pub struct Lock {
    _file: File,
}

/// What asking for a job's lock found.
#[derive(Debug)]
pub enum Claim {
    /// This runner holds it now.
    Held(Lock),
    /// Another runner holds it: `pid <n> on <host>` as its file says.
    Busy(String),
}

impl Store {
    fn lock_path(&self, name: &str) -> PathBuf {
        self.dir.join(LOCKS_FOLDER).join(format!("{name}.lock"))
    }

    /// Takes job `id`'s lock unless another runner holds it.
    pub fn claim_job(&self, id: &str) -> Result<Claim, Error> {
        let path = self.lock_path(id);
        let mut file = open(&path)?;
        match file.try_lock() {
            Ok(()) => Ok(Claim::Held(stamp(file, &path)?)),
            Err(TryLockError::WouldBlock) => {
                let mut holder = String::new();
                let _ = file.read_to_string(&mut holder);
                Ok(Claim::Busy(holder.trim().to_string()))
            }
            Err(TryLockError::Error(e)) => Err(io_err(&path, format!("could not lock: {e}"))),
        }
    }

    /// Waits for, then takes, the lock of the combined file `name`.
    pub fn lock_combined(&self, name: &str) -> Result<Lock, Error> {
        let path = self.lock_path(name);
        let file = open(&path)?;
        file.lock().map_err(|e| io_err(&path, format!("could not lock: {e}")))?;
        stamp(file, &path)
    }
}

fn open(path: &Path) -> Result<File, Error> {
    let dir = path.parent().expect("a lock has a folder");
    std::fs::create_dir_all(dir).map_err(|e| io_err(dir, e))?;
    OpenOptions::new().read(true).write(true).create(true).truncate(false).open(path).map_err(|e| io_err(path, e))
}

/// Writes the holder (pid and host) into a lock just taken.
fn stamp(mut file: File, path: &Path) -> Result<Lock, Error> {
    let holder = format!("pid {} on {}\n", std::process::id(), super::run_record::host());
    file.set_len(0).and_then(|()| file.rewind()).and_then(|()| file.write_all(holder.as_bytes())).map_err(|e| io_err(path, e))?;
    Ok(Lock { _file: file })
}
