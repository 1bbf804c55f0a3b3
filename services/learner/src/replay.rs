//! The replay buffer: a ring of transitions (o, a, r, o', done) stored as flat rows in one
//! allocation made at construction, and seeded uniform sampling into a reusable [`Batch`].

use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::Path;

use boidspe_shared::bus::fnv1a;
use rand::{Rng, SeedableRng};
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

    /// Writes the rows held, the ring's position and counters, and `sampler`'s state into
    /// `path` ([`REPLAY_MAGIC`], then little-endian u64s and f32s), for [`Replay::load`].
    pub fn save(&self, sampler: &ChaCha8Rng, path: &Path) -> Result<(), String> {
        let fail = |e: std::io::Error| format!("cannot write {}: {e}", path.display());
        let mut out = BufWriter::new(File::create(path).map_err(fail)?);
        out.write_all(REPLAY_MAGIC).map_err(fail)?;
        let position = sampler.get_word_pos();
        let key = sampler.get_seed();
        let key_word = |i: usize| u64::from_le_bytes(key[8 * i..8 * i + 8].try_into().expect("8 bytes"));
        let fields = [
            self.capacity as u64,
            self.obs_dim as u64,
            self.action_dim as u64,
            self.len as u64,
            self.next as u64,
            self.pushed,
            self.checksum(),
            position as u64,
            (position >> 64) as u64,
            sampler.get_stream(),
            key_word(0),
            key_word(1),
            key_word(2),
            key_word(3),
        ];
        for f in fields {
            out.write_all(&f.to_le_bytes()).map_err(fail)?;
        }
        for v in &self.data[..self.len * self.row] {
            out.write_all(&v.to_le_bytes()).map_err(fail)?;
        }
        out.flush().map_err(fail)
    }

    /// Restores what [`Replay::save`] wrote into this buffer (of the same capacity and row
    /// shape) and `sampler`; a file of another shape, cut short or with another checksum is
    /// refused and nothing changes.
    pub fn load(&mut self, sampler: &mut ChaCha8Rng, path: &Path) -> Result<(), String> {
        let bytes = std::fs::read(path).map_err(|e| format!("cannot read {}: {e}", path.display()))?;
        let bad = |what: String| format!("{}: {what}", path.display());
        let header = REPLAY_MAGIC.len() + REPLAY_FIELDS * 8;
        if bytes.len() < header || &bytes[..REPLAY_MAGIC.len()] != REPLAY_MAGIC {
            return Err(bad("not a replay buffer file".into()));
        }
        let field = |i: usize| {
            let at = REPLAY_MAGIC.len() + 8 * i;
            u64::from_le_bytes(bytes[at..at + 8].try_into().expect("8 bytes"))
        };
        let shape = [self.capacity, self.obs_dim, self.action_dim].map(|v| v as u64);
        if [field(0), field(1), field(2)] != shape {
            return Err(bad(format!(
                "capacity {} of rows ({} obs, {} actions), expected {} of ({}, {})",
                field(0),
                field(1),
                field(2),
                shape[0],
                shape[1],
                shape[2]
            )));
        }
        let (len, next) = (field(3) as usize, field(4) as usize);
        if len > self.capacity || next >= self.capacity.max(1) || bytes.len() != header + len * self.row * 4 {
            return Err(bad(format!("{len} rows (next {next}) in {} bytes", bytes.len())));
        }
        let mut restored = self.clone();
        for (slot, chunk) in restored.data.iter_mut().zip(bytes[header..].chunks_exact(4)) {
            *slot = f32::from_le_bytes(chunk.try_into().expect("4 bytes"));
        }
        (restored.len, restored.next, restored.pushed) = (len, next, field(5));
        if restored.checksum() != field(6) {
            return Err(bad("the rows do not match their checksum".into()));
        }
        *self = restored;
        let mut key = [0u8; 32];
        for (i, chunk) in key.chunks_exact_mut(8).enumerate() {
            chunk.copy_from_slice(&field(10 + i).to_le_bytes());
        }
        *sampler = ChaCha8Rng::from_seed(key);
        sampler.set_stream(field(9));
        sampler.set_word_pos(u128::from(field(7)) | (u128::from(field(8)) << 64));
        Ok(())
    }
}

/// The first bytes of a replay buffer file.
pub const REPLAY_MAGIC: &[u8; 8] = b"BPEREPL1";
/// The u64 fields after the magic: capacity, obs_dim, action_dim, len, next, pushed, checksum,
/// the sampler's word position (low, high), stream and key (4 words).
const REPLAY_FIELDS: usize = 14;

#[cfg(test)]
mod tests {
    use super::*;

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
    fn a_saved_buffer_loads_back_with_its_sampler_and_a_damaged_file_is_refused() {
        let dir = std::env::temp_dir().join(format!("boidspe-replay-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("replay.bin");
        let mut replay = Replay::new(4, 2, 1);
        for v in 0..6 {
            replay.push(&row(v as f32));
        }
        let mut sampler = ChaCha8Rng::seed_from_u64(9);
        let mut batch = Batch::default();
        replay.sample(&mut sampler, 5, &mut batch);
        replay.save(&sampler, &path).unwrap();

        let (mut restored, mut restored_sampler) = (Replay::new(4, 2, 1), ChaCha8Rng::seed_from_u64(0));
        restored.load(&mut restored_sampler, &path).unwrap();
        assert_eq!((restored.len(), restored.pushed(), restored.checksum()), (replay.len(), replay.pushed(), replay.checksum()));
        let (mut a, mut b) = (Batch::default(), Batch::default());
        replay.sample(&mut sampler, 16, &mut a);
        restored.sample(&mut restored_sampler, 16, &mut b);
        assert_eq!(a.rewards, b.rewards, "the sampler goes on where it was");
        restored.push(&row(7.0));
        replay.push(&row(7.0));
        assert_eq!(restored.checksum(), replay.checksum(), "the ring goes on where it was");

        let mut other = Replay::new(8, 2, 1);
        assert!(other.load(&mut restored_sampler, &path).unwrap_err().contains("capacity 4"));
        let mut bytes = std::fs::read(&path).unwrap();
        let last = bytes.len() - 1;
        bytes[last] ^= 0x40;
        std::fs::write(&path, &bytes).unwrap();
        let before = restored.checksum();
        assert!(restored.load(&mut restored_sampler, &path).unwrap_err().contains("checksum"));
        assert_eq!(restored.checksum(), before, "a refused file changes nothing");
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn a_row_splits_into_its_columns() {
        let mut batch = Batch::default();
        batch.push_row(&[1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0], 2, 1);
        assert_eq!((batch.obs.as_slice(), batch.actions.as_slice(), batch.rewards.as_slice()), (&[1.0, 2.0][..], &[3.0][..], &[4.0][..]));
        assert_eq!((batch.next_obs.as_slice(), batch.dones.as_slice()), (&[5.0, 6.0][..], &[7.0][..]));
    }
}
