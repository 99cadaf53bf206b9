//! Reverb's `SampleToInsertRatio` rate limiter: samples per insert held
//! within an error buffer, once `min_size` items are in. An insert waits
//! (returns false) while the learner is behind; a sample waits while it is
//! ahead. Items here are actor steps and samples are learner steps, so
//! "8 actor steps per learner step" is `samples_per_insert = 1/8`.

#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct RateLimiter {
    samples_per_insert: f64,
    min_size: u64,
    min_diff: f64,
    max_diff: f64,
    inserts: u64,
    samples: u64,
}

impl RateLimiter {
    /// `error_buffer` is in samples: how far the ratio may drift before one side waits.
    pub fn new(samples_per_insert: f64, min_size: u64, error_buffer: f64) -> Self {
        let offset = samples_per_insert * min_size as f64;
        Self { samples_per_insert, min_size, min_diff: offset - error_buffer, max_diff: offset + error_buffer, inserts: 0, samples: 0 }
    }

    fn diff(&self, inserts: u64, samples: u64) -> f64 {
        inserts as f64 * self.samples_per_insert - samples as f64
    }

    /// Whether one more insert keeps the learner within the buffer.
    pub fn can_insert(&self) -> bool {
        self.inserts < self.min_size || self.diff(self.inserts + 1, self.samples) <= self.max_diff
    }

    pub fn can_sample(&self) -> bool {
        self.inserts >= self.min_size && self.diff(self.inserts, self.samples + 1) >= self.min_diff
    }

    pub fn insert(&mut self) {
        self.inserts += 1;
    }

    pub fn sample(&mut self) {
        self.samples += 1;
    }

    pub fn inserts(&self) -> u64 {
        self.inserts
    }

    pub fn samples(&self) -> u64 {
        self.samples
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_ratio_holds_within_its_error_buffer() {
        for (ratio, buffer) in [(1.0 / 8.0, 1.0), (1.0 / 16.0, 2.0), (0.5, 1.0)] {
            let mut rl = RateLimiter::new(ratio, 100, buffer);
            for _ in 0..20_000 {
                if rl.can_insert() {
                    rl.insert();
                } else {
                    assert!(rl.can_sample(), "neither side may go: a deadlock");
                    rl.sample();
                }
                if rl.inserts() >= 100 {
                    let expected = (rl.inserts() - 100) as f64 * ratio;
                    assert!((rl.samples() as f64 - expected).abs() <= buffer + 1.0, "{} samples after {} inserts", rl.samples(), rl.inserts());
                }
            }
            assert!(rl.samples() > 0);
        }
    }

    #[test]
    fn no_sample_before_min_size() {
        let mut rl = RateLimiter::new(1.0, 5, 1.0);
        for _ in 0..4 {
            assert!(!rl.can_sample());
            rl.insert();
        }
        rl.insert();
        assert!(rl.can_sample());
    }
}
