//! Episode traces: the per-step reward, uprightness and root position of
//! each finished evaluation episode, in `<entry>/traces/<job-id>/episode-<k>.csv`,
//! for what an episode's return hides (a gait that fades, a flip, a drift
//! into a wall). Written before the episode's record, so a stored episode
//! always has its trace; nothing decides a cell or a claim from it.

use std::io::Write;
use std::path::PathBuf;

use super::integrity::write_atomically;
use super::Store;
use crate::Error;

/// The columns of a trace file.
pub const HEADER: &str = "step,reward,upright,x,y,z,action_rms";
/// The columns of the first builds' trace files (no height, no action size): still read.
const HEADER_V1: &str = "step,reward,upright,x,y";

/// One control step of an episode.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TraceStep {
    pub reward: f64,
    /// The world's z axis in the root frame, its z component: 1 upright, −1 on its back.
    pub upright: f64,
    /// The root's world position after the step (x along the walk, y across
    /// it, z its height); z is NaN in traces of the first builds.
    pub x: f64,
    pub y: f64,
    pub z: f64,
    /// The root mean square of the action taken (each component in [−1, 1]);
    /// NaN in traces of the first builds.
    pub action_rms: f64,
}

impl Store {
    /// The trace file of episode `k` of job `id`.
    pub fn trace_path(&self, id: &str, k: usize) -> PathBuf {
        self.dir().join("traces").join(id).join(format!("episode-{k}.csv"))
    }

    /// Writes episode `k`'s trace whole (temporary file, then rename).
    pub fn save_trace(&self, id: &str, k: usize, steps: &[TraceStep]) -> Result<(), Error> {
        let path = self.trace_path(id, k);
        if let Some(dir) = path.parent() {
            std::fs::create_dir_all(dir).map_err(|e| Error::Results(format!("{}: {e}", dir.display())))?;
        }
        write_atomically(&path, |f| {
            let mut text = format!("{HEADER}\n");
            for (i, s) in steps.iter().enumerate() {
                text.push_str(&format!("{i},{},{},{},{},{},{}\n", s.reward, s.upright, s.x, s.y, s.z, s.action_rms));
            }
            f.write_all(text.as_bytes()).map_err(|e| e.to_string())
        })
    }

    /// Reads episode `k`'s trace of job `id`, if stored; a damaged file is an error naming it.
    pub fn load_trace(&self, id: &str, k: usize) -> Result<Option<Vec<TraceStep>>, Error> {
        let path = self.trace_path(id, k);
        let Ok(text) = std::fs::read_to_string(&path) else { return Ok(None) };
        let bad = |line: usize| Error::Results(format!("{}: line {line} is not `{HEADER}` (fix: delete the file; rerun the job to write it again)", path.display()));
        let mut lines = text.lines();
        let columns = match lines.next() {
            Some(HEADER) => 7,
            Some(HEADER_V1) => 5,
            _ => return Err(bad(1)),
        };
        lines
            .enumerate()
            .map(|(i, line)| {
                let v: Vec<f64> = line.split(',').skip(1).map(str::parse).collect::<Result<_, _>>().map_err(|_| bad(i + 2))?;
                match (columns, &v[..]) {
                    (7, &[reward, upright, x, y, z, action_rms]) => Ok(TraceStep { reward, upright, x, y, z, action_rms }),
                    (5, &[reward, upright, x, y]) => Ok(TraceStep { reward, upright, x, y, z: f64::NAN, action_rms: f64::NAN }),
                    _ => Err(bad(i + 2)),
                }
            })
            .collect::<Result<Vec<_>, _>>()
            .map(Some)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn store() -> Store {
        let dir = std::env::temp_dir().join(format!("mbrl-traces-{}-{:?}", std::process::id(), std::thread::current().id()));
        let _ = std::fs::remove_dir_all(&dir);
        Store::new(&dir, "entry")
    }

    #[test]
    fn a_trace_reads_back_as_written_and_a_damaged_one_is_refused() {
        let store = store();
        let steps = [TraceStep { reward: 0.5, upright: 0.9, x: 1.0, y: -0.25, z: 0.55, action_rms: 0.7 }; 3];
        store.save_trace("job", 0, &steps).unwrap();
        assert_eq!(store.load_trace("job", 0).unwrap().unwrap(), steps);
        assert_eq!(store.load_trace("job", 1).unwrap(), None);
        std::fs::write(store.trace_path("job", 1), "step,reward,upright,x,y\n0,1,1,0,0\n").unwrap();
        let old = store.load_trace("job", 1).unwrap().unwrap();
        assert!(old[0].z.is_nan() && old[0].action_rms.is_nan() && old[0].reward == 1.0);
        std::fs::write(store.trace_path("job", 2), format!("{HEADER}\n0,1,1,0\n")).unwrap();
        let e = store.load_trace("job", 2).unwrap_err().to_string();
        assert!(e.contains("episode-2.csv") && e.contains("line 2"), "{e}");
        let _ = std::fs::remove_dir_all(store.dir());
    }
}
