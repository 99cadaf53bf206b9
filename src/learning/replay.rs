//! Replay of fixed-length sequences (T steps and T + 1 observations), a ring
//! of `capacity` sequences sampled uniformly with replacement, and the
//! actor-side writer that cuts episodes into such sequences. An episode
//! shorter than T (a body that fell at once) is padded to T and masked, as
//! acme's sequence adder pads, rather than dropped: its terminal step must
//! reach the critic.

use std::collections::HashMap;

use candle_core::{Result, Tensor};
use rand::Rng;
use rand_chacha::ChaCha8Rng;

use crate::nets::DEVICE;

/// Sizes of one sequence.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SequenceShape {
    pub steps: usize,
    pub obs: usize,
    pub actions: usize,
}

/// B sequences, each field flat and row-major: `obs` `[B, T+1, O]`,
/// `actions` `[B, T, A]`, the rest `[B, T]`.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Batch {
    pub obs: Vec<f32>,
    pub actions: Vec<f32>,
    pub rewards: Vec<f32>,
    /// 0 where the step ended the episode by termination, else 1.
    pub continues: Vec<f32>,
    /// log μ(a_t|s_t) of the behaviour policy at acting time.
    pub behaviour_log_prob: Vec<f32>,
    /// 1 for a step the episode took, 0 for padding after a short episode's
    /// end (padding only ever follows the real steps).
    pub mask: Vec<f32>,
}

impl Batch {
    fn fields(&self) -> [&Vec<f32>; 6] {
        [&self.obs, &self.actions, &self.rewards, &self.continues, &self.behaviour_log_prob, &self.mask]
    }

    fn fields_mut(&mut self) -> [&mut Vec<f32>; 6] {
        [&mut self.obs, &mut self.actions, &mut self.rewards, &mut self.continues, &mut self.behaviour_log_prob, &mut self.mask]
    }

    /// A batch of `b` whole sequences of `t` steps each (no padding), for
    /// the learner's tests and benchmarks.
    pub fn whole(obs: Vec<f32>, actions: Vec<f32>, rewards: Vec<f32>, continues: Vec<f32>, behaviour_log_prob: Vec<f32>) -> Self {
        let mask = vec![1.0; rewards.len()];
        Self { obs, actions, rewards, continues, behaviour_log_prob, mask }
    }

    /// The indices, among the batch's `B · T` steps, of the real (unpadded)
    /// ones; `None` when no step is padding.
    pub fn real_steps(&self) -> Option<Vec<u32>> {
        (!self.mask.iter().all(|&m| m == 1.0)).then(|| (0..self.mask.len() as u32).filter(|&i| self.mask[i as usize] == 1.0).collect())
    }

    /// The indices, among the batch's `B · (T + 1)` states, of the real
    /// ones: a sequence's first state, and each state a real step reached.
    /// `None` when no step is padding.
    pub fn real_states(&self, steps: usize) -> Option<Vec<u32>> {
        self.real_steps()?;
        let b = self.mask.len() / steps;
        let real = |s: usize, k: usize| k == 0 || self.mask[s * steps + k - 1] == 1.0;
        Some((0..b).flat_map(|s| (0..=steps).filter(move |&k| real(s, k)).map(move |k| (s * (steps + 1) + k) as u32)).collect())
    }
}

const FIELD_NAMES: [&str; 6] = ["obs", "actions", "rewards", "continues", "behaviour_log_prob", "mask"];

impl SequenceShape {
    fn field_lens(&self) -> [usize; 6] {
        let t = self.steps;
        [(t + 1) * self.obs, t * self.actions, t, t, t, t]
    }
}

pub struct Replay {
    shape: SequenceShape,
    capacity: usize,
    /// Sequences stored field by field, `len` of them, the oldest overwritten next at `next`.
    data: Batch,
    len: usize,
    next: usize,
    /// How many stored sequences are whole (not padded): those the learned model trains on.
    whole: usize,
}

impl Replay {
    pub fn new(shape: SequenceShape, capacity: usize) -> Self {
        Self { shape, capacity, data: Batch::default(), len: 0, next: 0, whole: 0 }
    }

    pub fn len(&self) -> usize {
        self.len
    }

    /// Stored sequences that are not padded.
    pub fn whole_len(&self) -> usize {
        self.whole
    }

    /// Whether stored sequence `i` is whole: padding only ever ends a sequence.
    fn is_whole(&self, i: usize) -> bool {
        let t = self.shape.steps;
        self.data.mask[i * t + t - 1] == 1.0
    }

    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    pub fn shape(&self) -> SequenceShape {
        self.shape
    }

    /// Stores one sequence (a batch of one), evicting the oldest when full.
    pub fn insert(&mut self, seq: &Batch) {
        let lens = self.shape.field_lens();
        let slot = self.next;
        if slot < self.len && self.is_whole(slot) {
            self.whole -= 1;
        }
        for ((dst, src), n) in self.data.fields_mut().into_iter().zip(seq.fields()).zip(lens) {
            debug_assert_eq!(src.len(), n);
            if slot == dst.len() / n {
                dst.extend_from_slice(src);
            } else {
                dst[slot * n..(slot + 1) * n].copy_from_slice(src);
            }
        }
        self.whole += usize::from(self.is_whole(slot));
        self.next = (self.next + 1) % self.capacity;
        self.len = (self.len + 1).min(self.capacity);
    }

    /// Stores the sequence a writer completed, if it completed one.
    pub fn extend_from(&mut self, seq: Option<Batch>) {
        if let Some(seq) = seq {
            self.insert(&seq);
        }
    }

    /// The observations of every stored sequence, `(T + 1) · O` numbers
    /// each, with its mask (`T` numbers: which steps are real).
    pub fn observations(&self) -> impl Iterator<Item = (&[f32], &[f32])> {
        let lens = self.shape.field_lens();
        self.data.obs.chunks(lens[0]).zip(self.data.mask.chunks(lens[5])).take(self.len)
    }

    /// `b` sequences drawn uniformly with replacement; `None` while replay is empty.
    pub fn sample(&self, b: usize, rng: &mut ChaCha8Rng) -> Option<Batch> {
        (self.len > 0).then(|| self.draw(b, rng, |_| true))
    }

    /// `b` whole (unpadded) sequences drawn uniformly with replacement among
    /// the whole ones; `None` while there are none. With no padded sequence
    /// stored it draws exactly as [`Self::sample`] does.
    pub fn sample_whole(&self, b: usize, rng: &mut ChaCha8Rng) -> Option<Batch> {
        (self.whole > 0).then(|| self.draw(b, rng, |i| self.is_whole(i)))
    }

    /// `b` draws of a stored index, each redrawn until `keep` accepts it.
    fn draw(&self, b: usize, rng: &mut ChaCha8Rng, keep: impl Fn(usize) -> bool) -> Batch {
        let lens = self.shape.field_lens();
        let mut out = Batch::default();
        for _ in 0..b {
            let i = loop {
                let i = rng.random_range(0..self.len);
                if keep(i) {
                    break i;
                }
            };
            for ((dst, src), n) in out.fields_mut().into_iter().zip(self.data.fields()).zip(lens) {
                dst.extend_from_slice(&src[i * n..(i + 1) * n]);
            }
        }
        out
    }

    /// Writes the contents into a checkpoint under `replay.*`.
    pub fn save_into(&self, map: &mut HashMap<String, Tensor>) -> Result<()> {
        for (name, v) in FIELD_NAMES.iter().zip(self.data.fields()) {
            map.insert(format!("replay.{name}"), Tensor::from_slice(v, v.len(), &DEVICE)?);
        }
        let cursor = [self.len as u32, self.next as u32];
        map.insert("replay.cursor".into(), Tensor::from_slice(&cursor, 2, &DEVICE)?);
        Ok(())
    }

    pub fn load_from(&mut self, map: &HashMap<String, Tensor>) -> Result<()> {
        let get = |k: &str| map.get(k).ok_or_else(|| candle_core::Error::Msg(format!("checkpoint has no `{k}`")));
        for (name, v) in FIELD_NAMES.iter().zip(self.data.fields_mut()) {
            // Checkpoints from before padding have no mask: every sequence they hold is whole.
            *v = match (*name, map.get(&format!("replay.{name}"))) {
                ("mask", None) => vec![],
                _ => get(&format!("replay.{name}"))?.to_vec1::<f32>()?,
            };
        }
        if self.data.mask.is_empty() {
            self.data.mask = vec![1.0; self.data.rewards.len()];
        }
        let cursor = get("replay.cursor")?.to_vec1::<u32>()?;
        let [len, next] = cursor[..] else {
            return Err(candle_core::Error::Msg(format!("checkpoint's `replay.cursor` holds {} numbers, not 2 (fix: delete the checkpoint folder to start over)", cursor.len())));
        };
        (self.len, self.next) = (len as usize, next as usize);
        let fix = "(fix: the same replay_capacity and sequence as the run that wrote it, or delete the checkpoint folder)";
        if self.len > self.capacity || self.next >= self.capacity {
            return Err(candle_core::Error::Msg(format!("checkpoint's `replay.cursor` holds {} sequences, next at {}, for a replay of {} {fix}", self.len, self.next, self.capacity)));
        }
        let lens = self.shape.field_lens();
        for ((name, v), n) in FIELD_NAMES.iter().zip(self.data.fields()).zip(lens) {
            if v.len() < self.len * n {
                return Err(candle_core::Error::Msg(format!("checkpoint's `replay.{name}` holds {} numbers for {} sequences of {n} {fix}", v.len(), self.len)));
            }
        }
        self.whole = (0..self.len).filter(|&i| self.is_whole(i)).count();
        Ok(())
    }
}

/// One actor step as replay stores it.
pub struct Transition<'a> {
    pub obs: &'a [f64],
    pub action: &'a [f64],
    pub behaviour_log_prob: f64,
    pub reward: f64,
    pub terminal: bool,
    pub next_obs: &'a [f64],
}

/// Cuts an episode into sequences of T steps, one every T steps; at the
/// episode's end a last, overlapping sequence covers its final T steps, so
/// no step (and in particular no terminal step) is left out. An episode of
/// fewer than T steps gives one sequence, padded after its last step.
pub struct SequenceWriter {
    shape: SequenceShape,
    episode: Batch,
    steps: usize,
    emitted_to: usize,
}

impl SequenceWriter {
    pub fn new(shape: SequenceShape) -> Self {
        Self { shape, episode: Batch::default(), steps: 0, emitted_to: 0 }
    }

    /// Adds one step; returns the sequence it completes, if any.
    pub fn push(&mut self, tr: &Transition<'_>) -> Option<Batch> {
        if self.steps == 0 {
            self.episode.obs.extend(tr.obs.iter().map(|&x| x as f32));
        }
        self.episode.obs.extend(tr.next_obs.iter().map(|&x| x as f32));
        self.episode.actions.extend(tr.action.iter().map(|&x| x as f32));
        self.episode.rewards.push(tr.reward as f32);
        self.episode.continues.push(if tr.terminal { 0.0 } else { 1.0 });
        self.episode.behaviour_log_prob.push(tr.behaviour_log_prob as f32);
        self.episode.mask.push(1.0);
        self.steps += 1;
        (self.steps - self.emitted_to == self.shape.steps).then(|| {
            self.emitted_to = self.steps;
            self.window(self.steps - self.shape.steps)
        })
    }

    /// Ends the episode: returns the overlapping last sequence when steps
    /// after the last emitted one remain (padded when the episode was
    /// shorter than T), and forgets the episode.
    pub fn finish(&mut self) -> Option<Batch> {
        let t = self.shape.steps;
        let last = match self.steps {
            0 => None,
            n if n < t => Some(self.padded()),
            n => (n > self.emitted_to).then(|| self.window(n - t)),
        };
        *self = Self::new(self.shape);
        last
    }

    /// The whole short episode, padded to T steps: the last observation
    /// repeated, zero actions, rewards and log-probabilities, no
    /// continuation, and a mask of 0 on every padded step.
    fn padded(&self) -> Batch {
        let SequenceShape { steps: t, obs: o, actions: a } = self.shape;
        let mut seq = self.episode.clone();
        let pad = t - self.steps;
        let last_obs = seq.obs[self.steps * o..].to_vec();
        for _ in 0..pad {
            seq.obs.extend_from_slice(&last_obs);
        }
        seq.actions.resize(t * a, 0.0);
        for v in [&mut seq.rewards, &mut seq.continues, &mut seq.behaviour_log_prob, &mut seq.mask] {
            v.resize(t, 0.0);
        }
        seq
    }

    fn window(&self, start: usize) -> Batch {
        let SequenceShape { steps: t, obs: o, actions: a } = self.shape;
        let e = &self.episode;
        Batch {
            obs: e.obs[start * o..(start + t + 1) * o].to_vec(),
            actions: e.actions[start * a..(start + t) * a].to_vec(),
            rewards: e.rewards[start..start + t].to_vec(),
            continues: e.continues[start..start + t].to_vec(),
            behaviour_log_prob: e.behaviour_log_prob[start..start + t].to_vec(),
            mask: e.mask[start..start + t].to_vec(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    fn step(i: usize, terminal: bool) -> (Vec<f64>, Vec<f64>, f64, bool, Vec<f64>) {
        (vec![i as f64], vec![-(i as f64)], i as f64, terminal, vec![(i + 1) as f64])
    }

    #[test]
    fn the_writer_cuts_sequences_and_covers_the_episode_end() {
        let shape = SequenceShape { steps: 3, obs: 1, actions: 1 };
        let mut w = SequenceWriter::new(shape);
        let mut out = vec![];
        for i in 0..7 {
            let (o, a, r, t, n) = step(i, i == 6);
            let tr = Transition { obs: &o, action: &a, behaviour_log_prob: 0.0, reward: r, terminal: t, next_obs: &n };
            out.extend(w.push(&tr));
        }
        out.extend(w.finish());
        assert_eq!(out.len(), 3);
        assert_eq!(out[0].obs, vec![0.0, 1.0, 2.0, 3.0]);
        assert_eq!(out[1].rewards, vec![3.0, 4.0, 5.0]);
        // The last covers steps 4..7 and ends on the terminal step.
        assert_eq!(out[2].rewards, vec![4.0, 5.0, 6.0]);
        assert_eq!(out[2].continues, vec![1.0, 1.0, 0.0]);
        assert_eq!(out[2].obs, vec![4.0, 5.0, 6.0, 7.0]);
    }

    #[test]
    fn replay_evicts_the_oldest_and_round_trips_through_a_checkpoint() {
        let shape = SequenceShape { steps: 1, obs: 1, actions: 1 };
        let mut r = Replay::new(shape, 2);
        for i in 0..3 {
            let f = i as f32;
            r.insert(&Batch::whole(vec![f, f], vec![f], vec![f], vec![1.0], vec![0.0]));
        }
        assert_eq!(r.len(), 2);
        let mut rng = ChaCha8Rng::seed_from_u64(0);
        let b = r.sample(50, &mut rng).unwrap();
        assert!(b.rewards.iter().all(|&x| x == 1.0 || x == 2.0), "sequence 0 was evicted");
        let mut map = HashMap::new();
        r.save_into(&mut map).unwrap();
        let mut back = Replay::new(shape, 2);
        back.load_from(&map).unwrap();
        let mut rng2 = ChaCha8Rng::seed_from_u64(0);
        assert_eq!(back.sample(50, &mut rng2).unwrap(), b);
    }

    #[test]
    fn a_short_episode_is_padded_and_masked_not_dropped() {
        let shape = SequenceShape { steps: 4, obs: 1, actions: 1 };
        let mut w = SequenceWriter::new(shape);
        for i in 0..2 {
            let (o, a, r, t, n) = step(i, i == 1);
            let tr = Transition { obs: &o, action: &a, behaviour_log_prob: -0.5, reward: r, terminal: t, next_obs: &n };
            assert!(w.push(&tr).is_none());
        }
        let seq = w.finish().expect("a short episode gives a sequence");
        assert_eq!(seq.obs, vec![0.0, 1.0, 2.0, 2.0, 2.0]);
        assert_eq!(seq.rewards, vec![0.0, 1.0, 0.0, 0.0]);
        assert_eq!(seq.continues, vec![1.0, 0.0, 0.0, 0.0], "the terminal step is kept");
        assert_eq!(seq.mask, vec![1.0, 1.0, 0.0, 0.0]);
        assert_eq!(seq.real_steps(), Some(vec![0, 1]));
        assert_eq!(seq.real_states(4), Some(vec![0, 1, 2]));
        let mut r = Replay::new(shape, 3);
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        assert!(r.sample(2, &mut rng).is_none(), "an empty replay cannot be sampled");
        r.insert(&seq);
        assert_eq!((r.len(), r.whole_len()), (1, 0));
        assert_eq!(r.sample(2, &mut rng).unwrap().mask, [seq.mask.clone(), seq.mask.clone()].concat());
        assert!(r.sample_whole(2, &mut rng).is_none(), "the model waits for a whole sequence");
        let whole = Batch::whole(vec![9.0; 5], vec![0.0; 4], vec![1.0; 4], vec![1.0; 4], vec![0.0; 4]);
        r.insert(&whole);
        assert_eq!(r.whole_len(), 1);
        assert!(r.sample_whole(20, &mut rng).unwrap().obs.iter().all(|&x| x == 9.0));
        // Evicting it leaves no whole sequence behind.
        r.insert(&seq);
        r.insert(&seq);
        assert_eq!((r.len(), r.whole_len()), (3, 1));
        r.insert(&seq);
        assert_eq!((r.len(), r.whole_len()), (3, 0));
    }
}
