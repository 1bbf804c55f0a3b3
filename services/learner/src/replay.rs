//! The replay buffer: a ring of transitions (o, a, r, o', done) stored as flat rows in one
//! allocation made at construction, and seeded uniform sampling into a reusable [`Batch`].

use boidspe_shared::bus::fnv1a;
use rand::Rng;
use rand_chacha::ChaCha8Rng;

/// Floats in one transition row: o, a, r, o', done.
pub fn row_len(obs_dim: usize, action_dim: usize) -> usize {
    2 * obs_dim + action_dim + 2
}

/// A batch of transitions, column by column; its buffers are reused from one sample to the next.
#[derive(Clone, Debug, Default)]
pub struct Batch {
    pub size: usize,
    pub obs: Vec<f32>,
    pub actions: Vec<f32>,
    pub rewards: Vec<f32>,
    pub next_obs: Vec<f32>,
    /// 1 where the episode ended with the transition (no bootstrapping), else 0.
    pub dones: Vec<f32>,
}

impl Batch {
    pub fn with_capacity(size: usize, obs_dim: usize, action_dim: usize) -> Self {
        Self {
            size: 0,
            obs: Vec::with_capacity(size * obs_dim),
            actions: Vec::with_capacity(size * action_dim),
            rewards: Vec::with_capacity(size),
            next_obs: Vec::with_capacity(size * obs_dim),
            dones: Vec::with_capacity(size),
        }
    }

    fn clear(&mut self) {
        self.size = 0;
        for v in [&mut self.obs, &mut self.actions, &mut self.rewards, &mut self.next_obs, &mut self.dones] {
            v.clear();
        }
    }

    /// Appends one transition row.
    pub fn push_row(&mut self, row: &[f32], obs_dim: usize, action_dim: usize) {
        let (o, rest) = row.split_at(obs_dim);
        let (a, rest) = rest.split_at(action_dim);
        let (r, rest) = rest.split_at(1);
        let (o2, d) = rest.split_at(obs_dim);
        self.obs.extend_from_slice(o);
        self.actions.extend_from_slice(a);
        self.rewards.extend_from_slice(r);
        self.next_obs.extend_from_slice(o2);
        self.dones.extend_from_slice(d);
        self.size += 1;
    }
}

#[derive(Clone, Debug)]
pub struct Replay {
    obs_dim: usize,
    action_dim: usize,
    row: usize,
    capacity: usize,
    data: Vec<f32>,
    /// Rows held (≤ capacity).
    len: usize,
    /// Where the next row goes.
    next: usize,
    /// Rows ever pushed.
    pushed: u64,
}

impl Replay {
    pub fn new(capacity: usize, obs_dim: usize, action_dim: usize) -> Self {
        let row = row_len(obs_dim, action_dim);
        Self { obs_dim, action_dim, row, capacity, data: vec![0.0; capacity * row], len: 0, next: 0, pushed: 0 }
    }

    pub fn len(&self) -> usize {
        self.len
    }

    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    pub fn pushed(&self) -> u64 {
        self.pushed
    }

    /// Stores one row (length [`row_len`]), overwriting the oldest once full.
    pub fn push(&mut self, row: &[f32]) {
        self.push_from(row.iter().copied());
    }

    /// Stores the row `values` yields (its first [`row_len`] values).
    pub fn push_from(&mut self, values: impl Iterator<Item = f32>) {
        let at = self.next * self.row;
        for (slot, v) in self.data[at..at + self.row].iter_mut().zip(values) {
            *slot = v;
        }
        self.next = (self.next + 1) % self.capacity;
        self.len = (self.len + 1).min(self.capacity);
        self.pushed += 1;
    }

    /// `size` rows drawn uniformly with replacement into `batch`.
    pub fn sample(&self, rng: &mut ChaCha8Rng, size: usize, batch: &mut Batch) {
        batch.clear();
        for _ in 0..size {
            let i = rng.random_range(0..self.len);
            batch.push_row(&self.data[i * self.row..(i + 1) * self.row], self.obs_dim, self.action_dim);
        }
    }

    /// FNV-1a over the rows held, oldest first: equal contents give equal checksums.
    pub fn checksum(&self) -> u64 {
        let start = if self.len < self.capacity { 0 } else { self.next };
        let bytes: Vec<u8> = (0..self.len)
            .flat_map(|k| {
                let i = (start + k) % self.capacity;
                self.data[i * self.row..(i + 1) * self.row].iter().flat_map(|f| f.to_le_bytes())
            })
            .collect();
        fnv1a(&bytes)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    fn row(v: f32) -> Vec<f32> {
        vec![v; row_len(2, 1)]
    }

    #[test]
    fn the_ring_keeps_the_newest_rows_and_samples_only_what_it_holds() {
        let mut replay = Replay::new(3, 2, 1);
        for v in 0..5 {
            replay.push(&row(v as f32));
        }
        assert_eq!((replay.len(), replay.pushed()), (3, 5));
        let mut batch = Batch::with_capacity(64, 2, 1);
        replay.sample(&mut ChaCha8Rng::seed_from_u64(1), 64, &mut batch);
        assert_eq!(batch.size, 64);
        assert!(batch.rewards.iter().all(|r| (2.0..=4.0).contains(r)), "{:?}", batch.rewards);
        let mut again = Batch::default();
        replay.sample(&mut ChaCha8Rng::seed_from_u64(1), 64, &mut again);
        assert_eq!(batch.rewards, again.rewards, "seeded");
        let mut same = Replay::new(3, 2, 1);
        for v in 2..5 {
            same.push(&row(v as f32));
        }
        assert_eq!(replay.checksum(), same.checksum(), "oldest first, wherever the ring starts");
    }

    #[test]
    fn a_row_splits_into_its_columns() {
        let mut batch = Batch::default();
        batch.push_row(&[1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0], 2, 1);
        assert_eq!((batch.obs.as_slice(), batch.actions.as_slice(), batch.rewards.as_slice()), (&[1.0, 2.0][..], &[3.0][..], &[4.0][..]));
        assert_eq!((batch.next_obs.as_slice(), batch.dones.as_slice()), (&[5.0, 6.0][..], &[7.0][..]));
    }
}
