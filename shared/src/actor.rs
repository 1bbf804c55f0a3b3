//! The actor network as every process sees it: its layout (dims, activations), the flat weights
//! format the learner exports and the policy runs, and a plain f32 forward pass.
//!
//! The format (also `docs/learner-protocol.md`): layer after layer, the weight matrix row-major
//! as `[in][out]` (one row per input, burn's own layout), then the `out` biases. Row per input
//! lets the forward pass add `x_i · row_i` into all outputs at once, which the compiler
//! vectorises; a dot product per output would need reassociated float sums to do so. Hidden layers use ReLU, the
//! output layer tanh, so every action component lies in [−1, 1]. The layout hash covers the dims,
//! the activations and this ordering, so a blob of another layout is refused, never misread.

use crate::hash::fnv1a;
use crate::observation::obs_dim;
use crate::scenario::Scenario;

/// Dims of the actor: obs → `hidden[0]` → `hidden[1]` → action.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ActorLayout {
    pub obs_dim: u32,
    pub hidden: [u32; 2],
    pub action_dim: u32,
}

impl ActorLayout {
    /// The layout of the actor of a scenario's arena.
    pub fn of_scenario(s: &Scenario) -> Self {
        ActorLayout {
            obs_dim: obs_dim(s.uavs_per_arena()),
            hidden: s.learner.hidden,
            action_dim: s.learner.action.dim(),
        }
    }

    /// (inputs, outputs) of each layer.
    pub fn layers(&self) -> [(usize, usize); 3] {
        let [h1, h2] = self.hidden.map(|h| h as usize);
        [(self.obs_dim as usize, h1), (h1, h2), (h2, self.action_dim as usize)]
    }

    /// Floats in a weights blob of this layout.
    pub fn param_count(&self) -> usize {
        self.layers().iter().map(|(i, o)| o * i + o).sum()
    }

    /// Identifies the layout: dims, activations and the blob's ordering.
    pub fn hash(&self) -> u64 {
        let [h1, h2] = self.hidden;
        let text = format!(
            "boidspe.actor.v1 mlp obs={} relu{h1} relu{h2} tanh{} W[in][out]+b f32",
            self.obs_dim, self.action_dim
        );
        fnv1a(text.as_bytes())
    }
}

/// Why a weights blob was refused.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum WeightsError {
    #[error("weights of layout {found:016x}, expected {expected:016x}")]
    Layout { found: u64, expected: u64 },
    #[error("{found} weights, the layout needs {expected}")]
    Length { found: usize, expected: usize },
    #[error("weight {index} is not finite ({value})")]
    NonFinite { index: usize, value: f32 },
}

/// Checks a blob against `layout`: its hash, its length, and that every weight is finite.
pub fn check_weights(layout: &ActorLayout, hash: u64, weights: &[f32]) -> Result<(), WeightsError> {
    if hash != layout.hash() {
        return Err(WeightsError::Layout { found: hash, expected: layout.hash() });
    }
    if weights.len() != layout.param_count() {
        return Err(WeightsError::Length { found: weights.len(), expected: layout.param_count() });
    }
    match weights.iter().position(|w| !w.is_finite()) {
        Some(index) => Err(WeightsError::NonFinite { index, value: weights[index] }),
        None => Ok(()),
    }
}

/// First bytes of a weights file.
pub const WEIGHTS_MAGIC: &[u8; 8] = b"BPEACTR1";

/// Writes a weights file: [`WEIGHTS_MAGIC`], the layout hash (u64), `obs_dim`, `hidden[0]`,
/// `hidden[1]`, `action_dim` (u32 each), the weight count (u64), then the weights (f32); all
/// little-endian.
pub fn write_weights_file(path: &std::path::Path, layout: &ActorLayout, weights: &[f32]) -> std::io::Result<()> {
    let mut bytes = Vec::with_capacity(40 + 4 * weights.len());
    bytes.extend_from_slice(WEIGHTS_MAGIC);
    bytes.extend_from_slice(&layout.hash().to_le_bytes());
    for d in [layout.obs_dim, layout.hidden[0], layout.hidden[1], layout.action_dim] {
        bytes.extend_from_slice(&d.to_le_bytes());
    }
    bytes.extend_from_slice(&(weights.len() as u64).to_le_bytes());
    bytes.extend(weights.iter().flat_map(|w| w.to_le_bytes()));
    std::fs::write(path, bytes)
}

/// Why a weights file cannot be used.
#[derive(Debug, thiserror::Error)]
pub enum WeightsFileError {
    #[error("cannot read {}: {source}", path.display())]
    Read { path: std::path::PathBuf, source: std::io::Error },
    #[error("{} is not a weights file: {what}", path.display())]
    NotWeights { path: std::path::PathBuf, what: String },
    #[error("{}: {source}", path.display())]
    Refused { path: std::path::PathBuf, source: WeightsError },
}

/// Reads a file [`write_weights_file`] wrote: (layout hash, weights).
pub fn read_weights_file(path: &std::path::Path) -> Result<(u64, Vec<f32>), WeightsFileError> {
    let bytes = std::fs::read(path).map_err(|source| WeightsFileError::Read { path: path.into(), source })?;
    let bad = |what: String| WeightsFileError::NotWeights { path: path.into(), what };
    if bytes.len() < 40 || &bytes[..8] != WEIGHTS_MAGIC {
        return Err(bad("no BPEACTR1 header".into()));
    }
    let hash = u64::from_le_bytes(bytes[8..16].try_into().expect("8 bytes"));
    let count = u64::from_le_bytes(bytes[32..40].try_into().expect("8 bytes")) as usize;
    if bytes.len() != 40 + 4 * count {
        return Err(bad(format!("{} bytes of weights for a count of {count}", bytes.len() - 40)));
    }
    Ok((hash, bytes[40..].chunks_exact(4).map(|c| f32::from_le_bytes(c.try_into().expect("4 bytes"))).collect()))
}

/// The actor with its weights and scratch space: a forward pass allocates nothing.
#[derive(Clone, Debug)]
pub struct FlatActor {
    layout: ActorLayout,
    weights: Vec<f32>,
    hidden: [Vec<f32>; 2],
}

impl FlatActor {
    /// An actor of `layout` with all weights zero (it outputs zero until weights arrive).
    pub fn zeros(layout: ActorLayout) -> Self {
        let [h1, h2] = layout.hidden.map(|h| vec![0.0; h as usize]);
        Self { weights: vec![0.0; layout.param_count()], layout, hidden: [h1, h2] }
    }

    pub fn layout(&self) -> &ActorLayout {
        &self.layout
    }

    pub fn weights(&self) -> &[f32] {
        &self.weights
    }

    /// Replaces the weights after [`check_weights`]; on error the old ones stay.
    pub fn load(&mut self, hash: u64, weights: &[f32]) -> Result<(), WeightsError> {
        check_weights(&self.layout, hash, weights)?;
        self.weights.copy_from_slice(weights);
        Ok(())
    }

    /// The action for `obs` (length `obs_dim`) into `out` (length `action_dim`).
    pub fn act(&mut self, obs: &[f32], out: &mut [f32]) {
        let [l1, l2, l3] = self.layout.layers();
        let (w1, rest) = self.weights.split_at(l1.0 * l1.1 + l1.1);
        let (w2, w3) = rest.split_at(l2.0 * l2.1 + l2.1);
        let [h1, h2] = &mut self.hidden;
        dense(w1, obs, h1, |x| x.max(0.0));
        dense(w2, h1, h2, |x| x.max(0.0));
        dense(w3, h2, &mut out[..l3.1], f32::tanh);
    }
}

/// `out = f(xᵀW + b)` for a block holding W as `[in][out]` then b.
fn dense(block: &[f32], x: &[f32], out: &mut [f32], f: impl Fn(f32) -> f32) {
    let (w, b) = block.split_at(out.len() * x.len());
    out.copy_from_slice(b);
    for (xi, row) in x.iter().zip(w.chunks_exact(out.len())) {
        for (o, wi) in out.iter_mut().zip(row) {
            *o += xi * wi;
        }
    }
    for o in out.iter_mut() {
        *o = f(*o);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_weights_file_reads_back_what_was_written() {
        let path = std::env::temp_dir().join(format!("boidspe-weights-{}.weights", std::process::id()));
        let weights: Vec<f32> = (0..TINY.param_count()).map(|i| i as f32 * 0.25).collect();
        write_weights_file(&path, &TINY, &weights).unwrap();
        assert_eq!(read_weights_file(&path).unwrap(), (TINY.hash(), weights));
        std::fs::write(&path, b"not weights").unwrap();
        assert!(read_weights_file(&path).unwrap_err().to_string().contains("not a weights file"));
        std::fs::remove_file(&path).unwrap();
    }

    const TINY: ActorLayout = ActorLayout { obs_dim: 2, hidden: [2, 2], action_dim: 1 };

    #[test]
    fn the_forward_pass_follows_the_documented_order() {
        let mut actor = FlatActor::zeros(TINY);
        // Layer 1: W = [[1, 0], [0, -1]], b = [0, 0]; layer 2: identity, b = [0, 1]; layer 3: W = [[1], [1]], b = 0.
        let w = [1.0, 0.0, 0.0, -1.0, 0.0, 0.0, 1.0, 0.0, 0.0, 1.0, 0.0, 1.0, 1.0, 1.0, 0.0];
        actor.load(TINY.hash(), &w).unwrap();
        let mut out = [0.0];
        // h1 = relu([0.5, -(-0.25)]) = [0.5, 0.25]; h2 = [0.5, 1.25]; out = tanh(1.75).
        actor.act(&[0.5, -0.25], &mut out);
        assert!((out[0] - 1.75f32.tanh()).abs() < 1e-6, "{out:?}");
    }

    #[test]
    fn blobs_of_another_layout_or_with_a_nan_are_refused_and_leave_the_weights() {
        let mut actor = FlatActor::zeros(TINY);
        let good = vec![0.5; TINY.param_count()];
        actor.load(TINY.hash(), &good).unwrap();
        let other = ActorLayout { obs_dim: 3, ..TINY };
        assert!(matches!(actor.load(other.hash(), &good), Err(WeightsError::Layout { .. })));
        assert!(matches!(actor.load(TINY.hash(), &good[1..]), Err(WeightsError::Length { .. })));
        let mut bad = good.clone();
        bad[7] = f32::NAN;
        assert!(matches!(actor.load(TINY.hash(), &bad), Err(WeightsError::NonFinite { index: 7, .. })));
        assert_eq!(actor.weights(), &good[..]);
    }
}
