//! The replay buffer: a ring of transitions (o, a, r, o', terminated, truncated) stored as flat rows in one memory
//! map made at construction (a file of the run, so that it outlives a killed learner), and seeded
//! uniform sampling into a reusable [`Batch`].

use std::fs::{File, OpenOptions};
use std::path::{Path, PathBuf};

use boidspe_shared::hash::fnv1a;
pub use boidspe_shared::messages::transition_row_len as row_len;
use memmap2::MmapMut;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// A batch of transitions, column by column; its buffers are reused from one sample to the next.
#[derive(Clone, Debug, Default)]
pub struct Batch {
    pub size: usize,
    pub obs: Vec<f32>,
    pub actions: Vec<f32>,
    pub rewards: Vec<f32>,
    pub next_obs: Vec<f32>,
    /// 1 where the episode terminated with the transition (no bootstrapping), else 0; a
    /// transition cut off by the time limit is bootstrapped from its o'.
    pub terminated: Vec<f32>,
}

impl Batch {
    pub fn with_capacity(size: usize, obs_dim: usize, action_dim: usize) -> Self {
        Self {
            size: 0,
            obs: Vec::with_capacity(size * obs_dim),
            actions: Vec::with_capacity(size * action_dim),
            rewards: Vec::with_capacity(size),
            next_obs: Vec::with_capacity(size * obs_dim),
            terminated: Vec::with_capacity(size),
        }
    }

    fn clear(&mut self) {
        self.size = 0;
        for v in [&mut self.obs, &mut self.actions, &mut self.rewards, &mut self.next_obs, &mut self.terminated] {
            v.clear();
        }
    }

    /// Appends one transition row.
    pub fn push_row(&mut self, row: &[f32], obs_dim: usize, action_dim: usize) {
        let (o, rest) = row.split_at(obs_dim);
        let (a, rest) = rest.split_at(action_dim);
        let (r, rest) = rest.split_at(1);
        let (o2, ends) = rest.split_at(obs_dim);
        self.obs.extend_from_slice(o);
        self.actions.extend_from_slice(a);
        self.rewards.extend_from_slice(r);
        self.next_obs.extend_from_slice(o2);
        self.terminated.push(ends[0]);
        self.size += 1;
    }
}

/// The ring's header, as little-endian u64 words before the rows: [`REPLAY_MAGIC`], capacity,
/// obs_dim, action_dim, len, next, pushed, clean, checksum, the sampler's word position (low,
/// high), its stream and its key (4 words). `clean` is 1 from a [`Replay::checkpoint`] until the
/// next push; `checksum` and the sampler are those of the last checkpoint.
const HEADER_WORDS: usize = 16;
const HEADER_BYTES: usize = HEADER_WORDS * 8;
/// The first 8 bytes of a replay file.
pub const REPLAY_MAGIC: &[u8; 8] = b"BPEREPL3";
const CAPACITY: usize = 1;
const OBS_DIM: usize = 2;
const ACTION_DIM: usize = 3;
const LEN: usize = 4;
const NEXT: usize = 5;
const PUSHED: usize = 6;
const CLEAN: usize = 7;
const CHECKSUM: usize = 8;
const SAMPLER: usize = 9;

/// How a replay file came back ([`Replay::open`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Restored {
    /// As its last checkpoint left it: the checksum matched, the sampler goes on where it was.
    Checkpointed,
    /// Written to after its last checkpoint, by a learner that did not stop cleanly (killed): every
    /// row it counted is there; the sampler is the last checkpoint's.
    AfterCrash,
}

/// The replay buffer, in one memory map: a file in the run directory ([`Replay::create`],
/// [`Replay::open`]) whose rows a killed learner leaves behind (the kernel keeps a shared
/// mapping's pages), or anonymous memory ([`Replay::new`]).
#[derive(Debug)]
pub struct Replay {
    obs_dim: usize,
    action_dim: usize,
    row: usize,
    capacity: usize,
    map: MmapMut,
    /// Rows held (≤ capacity).
    len: usize,
    /// Where the next row goes.
    next: usize,
    /// Rows ever pushed.
    pushed: u64,
}

fn map_size(capacity: usize, row: usize) -> usize {
    HEADER_BYTES + capacity * row * 4
}

impl Replay {
    /// A buffer in anonymous memory.
    pub fn new(capacity: usize, obs_dim: usize, action_dim: usize) -> Self {
        let map = MmapMut::map_anon(map_size(capacity, row_len(obs_dim, action_dim)))
            .expect("anonymous memory for the replay buffer");
        Self::init(map, capacity, obs_dim, action_dim)
    }

    /// A new, empty buffer in the file `path` (sparse: only what is written takes disk space).
    pub fn create(path: &Path, capacity: usize, obs_dim: usize, action_dim: usize) -> Result<Self, ReplayError> {
        let fail = |source| ReplayError::Create { path: path.into(), source };
        let file = OpenOptions::new().read(true).write(true).create(true).truncate(true).open(path).map_err(fail)?;
        file.set_len(map_size(capacity, row_len(obs_dim, action_dim)) as u64).map_err(fail)?;
        Ok(Self::init(map_file(&file).map_err(fail)?, capacity, obs_dim, action_dim))
    }

    fn init(map: MmapMut, capacity: usize, obs_dim: usize, action_dim: usize) -> Self {
        let mut replay =
            Self { obs_dim, action_dim, row: row_len(obs_dim, action_dim), capacity, map, len: 0, next: 0, pushed: 0 };
        replay.map[..8].copy_from_slice(REPLAY_MAGIC);
        for (i, v) in [(CAPACITY, capacity), (OBS_DIM, obs_dim), (ACTION_DIM, action_dim)] {
            replay.set_word(i, v as u64);
        }
        replay.sync_counters();
        replay
    }

    /// The buffer a learner of this shape left in `path` — stopped, or killed — and `sampler` as
    /// of the buffer's last checkpoint. A file of another shape or a damaged one is refused.
    pub fn open(
        path: &Path,
        capacity: usize,
        obs_dim: usize,
        action_dim: usize,
        sampler: &mut ChaCha8Rng,
    ) -> Result<(Self, Restored), ReplayError> {
        let bad = |what: String| ReplayError::Refused { path: path.into(), what };
        let io = |source| ReplayError::Open { path: path.into(), source };
        let file = OpenOptions::new().read(true).write(true).open(path).map_err(io)?;
        let row = row_len(obs_dim, action_dim);
        let size = file.metadata().map_err(io)?.len();
        if size < HEADER_BYTES as u64 {
            return Err(bad("not a replay buffer file".into()));
        }
        let map = map_file(&file).map_err(io)?;
        let mut replay = Self { obs_dim, action_dim, row, capacity, map, len: 0, next: 0, pushed: 0 };
        if &replay.map[..8] != REPLAY_MAGIC {
            return Err(bad("not a replay buffer file".into()));
        }
        let shape = [replay.word(CAPACITY), replay.word(OBS_DIM), replay.word(ACTION_DIM)];
        if shape != [capacity, obs_dim, action_dim].map(|v| v as u64) || size != map_size(capacity, row) as u64 {
            return Err(bad(format!(
                "capacity {} of rows ({} obs, {} actions) in {size} bytes, expected {capacity} of ({obs_dim}, {action_dim})",
                shape[0], shape[1], shape[2]
            )));
        }
        let (len, next) = (replay.word(LEN) as usize, replay.word(NEXT) as usize);
        if len > capacity || next >= capacity.max(1) || (len < capacity && next != len) {
            return Err(bad(format!("{len} rows with the next at {next}")));
        }
        (replay.len, replay.next, replay.pushed) = (len, next, replay.word(PUSHED));
        let restored = if replay.word(CLEAN) == 1 {
            if replay.checksum() != replay.word(CHECKSUM) {
                return Err(bad("the rows do not match their checksum".into()));
            }
            Restored::Checkpointed
        } else {
            Restored::AfterCrash
        };
        if replay.word(CLEAN) == 1 || replay.word(SAMPLER + 3) != 0 {
            let mut key = [0u8; 32];
            for (i, chunk) in key.chunks_exact_mut(8).enumerate() {
                chunk.copy_from_slice(&replay.word(SAMPLER + 3 + i).to_le_bytes());
            }
            *sampler = ChaCha8Rng::from_seed(key);
            sampler.set_stream(replay.word(SAMPLER + 2));
            sampler.set_word_pos(u128::from(replay.word(SAMPLER)) | (u128::from(replay.word(SAMPLER + 1)) << 64));
        }
        Ok((replay, restored))
    }

    fn word(&self, i: usize) -> u64 {
        u64::from_le_bytes(self.map[8 * i..8 * i + 8].try_into().expect("8 bytes"))
    }

    fn set_word(&mut self, i: usize, v: u64) {
        self.map[8 * i..8 * i + 8].copy_from_slice(&v.to_le_bytes());
    }

    /// The counters into the header, after the row they count is written (a kill between the
    /// two leaves a row that is not counted, never a counted row half written).
    fn sync_counters(&mut self) {
        self.set_word(LEN, self.len as u64);
        self.set_word(NEXT, self.next as u64);
        self.set_word(PUSHED, self.pushed);
        self.set_word(CLEAN, 0);
    }

    fn rows(&self) -> &[f32] {
        bytemuck::cast_slice(&self.map[HEADER_BYTES..])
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
        let rows: &mut [f32] = bytemuck::cast_slice_mut(&mut self.map[HEADER_BYTES..]);
        for (slot, v) in rows[at..at + self.row].iter_mut().zip(values) {
            *slot = v;
        }
        self.next = (self.next + 1) % self.capacity;
        self.len = (self.len + 1).min(self.capacity);
        self.pushed += 1;
        self.sync_counters();
    }

    /// Stores the row `values` yields unless one of its values is not finite (it would poison
    /// every update that samples it); returns whether it stored it.
    pub fn push_if_finite(&mut self, values: impl Iterator<Item = f32> + Clone) -> bool {
        let finite = values.clone().take(self.row).all(f32::is_finite);
        if finite {
            self.push_from(values);
        }
        finite
    }

    /// `size` rows drawn uniformly with replacement into `batch`.
    pub fn sample(&self, rng: &mut ChaCha8Rng, size: usize, batch: &mut Batch) {
        batch.clear();
        let rows = self.rows();
        for _ in 0..size {
            let i = rng.random_range(0..self.len);
            batch.push_row(&rows[i * self.row..(i + 1) * self.row], self.obs_dim, self.action_dim);
        }
    }

    /// FNV-1a over the rows held, oldest first: equal contents give equal checksums.
    pub fn checksum(&self) -> u64 {
        let start = if self.len < self.capacity { 0 } else { self.next };
        let rows = self.rows();
        let bytes: Vec<u8> = (0..self.len)
            .flat_map(|k| {
                let i = (start + k) % self.capacity;
                rows[i * self.row..(i + 1) * self.row].iter().flat_map(|f| f.to_le_bytes())
            })
            .collect();
        fnv1a(&bytes)
    }

    /// Records the checksum and `sampler`'s state in the header, marks the buffer clean and
    /// flushes it to its file, so that [`Replay::open`] restores exactly this.
    pub fn checkpoint(&mut self, sampler: &ChaCha8Rng) -> Result<(), ReplayError> {
        let position = sampler.get_word_pos();
        let key = sampler.get_seed();
        let checksum = self.checksum();
        self.set_word(CHECKSUM, checksum);
        self.set_word(SAMPLER, position as u64);
        self.set_word(SAMPLER + 1, (position >> 64) as u64);
        self.set_word(SAMPLER + 2, sampler.get_stream());
        for i in 0..4 {
            self.set_word(SAMPLER + 3 + i, u64::from_le_bytes(key[8 * i..8 * i + 8].try_into().expect("8 bytes")));
        }
        self.set_word(CLEAN, 1);
        self.map.flush().map_err(ReplayError::Flush)
    }
}

/// Why a replay buffer file cannot be made, opened or written.
#[derive(Debug, thiserror::Error)]
pub enum ReplayError {
    #[error("cannot create the replay buffer {}: {source}", .path.display())]
    Create { path: PathBuf, source: std::io::Error },
    #[error("cannot open the replay buffer {}: {source}", .path.display())]
    Open { path: PathBuf, source: std::io::Error },
    #[error("replay buffer {}: {what}", .path.display())]
    Refused { path: PathBuf, what: String },
    #[error("cannot write the replay buffer: {0}")]
    Flush(std::io::Error),
}

/// Maps `file` shared and writable.
fn map_file(file: &File) -> std::io::Result<MmapMut> {
    // SAFETY: the file is this run's, in its run directory, written by this process alone
    // (one learner per run, the orchestrator starts a new one only after the old one is gone);
    // nothing truncates it while it is mapped.
    #[allow(unsafe_code)]
    unsafe {
        MmapMut::map_mut(file)
    }
}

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
    fn a_file_buffer_comes_back_after_a_checkpoint_and_after_a_crash_and_a_damaged_one_is_refused() {
        let dir = std::env::temp_dir().join(format!("boidspe-replay-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("replay.bin");
        let mut replay = Replay::create(&path, 4, 2, 1).unwrap();
        for v in 0..6 {
            replay.push(&row(v as f32));
        }
        let mut sampler = ChaCha8Rng::seed_from_u64(9);
        let mut batch = Batch::default();
        replay.sample(&mut sampler, 5, &mut batch);
        replay.checkpoint(&sampler).unwrap();

        let mut restored_sampler = ChaCha8Rng::seed_from_u64(0);
        let (restored, how) = Replay::open(&path, 4, 2, 1, &mut restored_sampler).unwrap();
        assert_eq!(how, Restored::Checkpointed);
        assert_eq!(
            (restored.len(), restored.pushed(), restored.checksum()),
            (replay.len(), replay.pushed(), replay.checksum())
        );
        let (mut a, mut b) = (Batch::default(), Batch::default());
        replay.sample(&mut sampler, 16, &mut a);
        restored.sample(&mut restored_sampler, 16, &mut b);
        assert_eq!(a.rewards, b.rewards, "the sampler goes on where it was");
        drop(restored);

        // Rows pushed after the checkpoint by a learner that never stops cleanly are all there.
        replay.push(&row(7.0));
        let (len, pushed, checksum) = (replay.len(), replay.pushed(), replay.checksum());
        std::mem::forget(replay);
        let (after_crash, how) = Replay::open(&path, 4, 2, 1, &mut restored_sampler).unwrap();
        assert_eq!(how, Restored::AfterCrash);
        assert_eq!((after_crash.len(), after_crash.pushed(), after_crash.checksum()), (len, pushed, checksum));
        drop(after_crash);

        assert!(Replay::open(&path, 8, 2, 1, &mut restored_sampler).unwrap_err().to_string().contains("capacity 4"));
        let mut again = Replay::open(&path, 4, 2, 1, &mut restored_sampler).unwrap().0;
        again.checkpoint(&restored_sampler).unwrap();
        drop(again);
        let mut bytes = std::fs::read(&path).unwrap();
        bytes[HEADER_BYTES + 4] ^= 0x40;
        std::fs::write(&path, &bytes).unwrap();
        assert!(Replay::open(&path, 4, 2, 1, &mut restored_sampler).unwrap_err().to_string().contains("checksum"));
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn a_row_with_a_non_finite_value_is_refused() {
        let mut replay = Replay::new(3, 2, 1);
        assert!(replay.push_if_finite(row(1.0).into_iter()));
        for bad in [f32::NAN, f32::INFINITY, f32::NEG_INFINITY] {
            let mut r = row(2.0);
            r[3] = bad;
            assert!(!replay.push_if_finite(r.into_iter()));
        }
        assert_eq!((replay.len(), replay.pushed()), (1, 1));
    }

    #[test]
    fn a_row_splits_into_its_columns() {
        let mut batch = Batch::default();
        batch.push_row(&[1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0], 2, 1);
        assert_eq!(
            (batch.obs.as_slice(), batch.actions.as_slice(), batch.rewards.as_slice()),
            (&[1.0, 2.0][..], &[3.0][..], &[4.0][..])
        );
        assert_eq!(
            (batch.next_obs.as_slice(), batch.terminated.as_slice()),
            (&[5.0, 6.0][..], &[7.0][..]),
            "truncated (8) is not a column"
        );
    }
}
