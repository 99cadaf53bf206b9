//! Shards of a budget's jobs, for running one budget as many processes
//! (a SLURM job array): shard I of N holds the jobs whose position in the
//! budget's plan is I modulo N. The plan's order is the
//! catalogue's, so every process that reads the same catalogue agrees on
//! it; round-robin gives every shard a share of every row and column.
//! Results are stored per job id, atomically, so shards never collide and a
//! requeued shard redoes only its unfinished jobs.

use std::fmt;
use std::str::FromStr;

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Shard {
    /// 0-based, as `SLURM_ARRAY_TASK_ID` of an array `0-(N-1)`.
    pub index: usize,
    pub count: usize,
}

impl Shard {
    /// Whether the job at `position` of the plan belongs to this shard.
    pub fn holds(&self, position: usize) -> bool {
        position % self.count == self.index
    }

    /// The items of `all` (in the plan's order) this shard holds.
    pub fn select<T: Clone>(&self, all: &[T]) -> Vec<T> {
        all.iter().enumerate().filter(|(i, _)| self.holds(*i)).map(|(_, j)| j.clone()).collect()
    }
}

impl FromStr for Shard {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, String> {
        let usage = || format!("--shard `{s}`: expected I/N with 0 <= I < N, e.g. 0/4 (I is 0-based, as SLURM_ARRAY_TASK_ID)");
        let (i, n) = s.split_once('/').ok_or_else(usage)?;
        let (index, count) = (i.trim().parse::<usize>().map_err(|_| usage())?, n.trim().parse::<usize>().map_err(|_| usage())?);
        if count == 0 || index >= count {
            return Err(usage());
        }
        Ok(Self { index, count })
    }
}

impl fmt::Display for Shard {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}/{}", self.index, self.count)
    }
}

#[cfg(test)]
mod tests {
    use super::Shard;

    #[test]
    fn shards_partition_the_jobs() {
        let jobs: Vec<usize> = (0..10).collect();
        let mut seen: Vec<usize> = (0..4).flat_map(|i| Shard { index: i, count: 4 }.select(&jobs)).collect();
        seen.sort();
        assert_eq!(seen, jobs, "every job in exactly one shard");
        assert_eq!(Shard { index: 1, count: 4 }.select(&jobs), vec![1, 5, 9]);
    }

    #[test]
    fn bad_shards_are_refused_with_the_form() {
        for bad in ["4/4", "1", "a/2", "0/0", "-1/3"] {
            let e = bad.parse::<Shard>().unwrap_err();
            assert!(e.contains("I/N") && e.contains(bad), "{e}");
        }
        assert_eq!("2/3".parse::<Shard>(), Ok(Shard { index: 2, count: 3 }));
    }
}
