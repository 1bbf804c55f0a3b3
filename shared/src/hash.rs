//! A stable hash for run ids, scenario texts and actor layouts. A leaf: it imports nothing of the
//! crate.

/// FNV-1a, 64 bits (not for security).
pub fn fnv1a(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325, |h, b| (h ^ u64::from(*b)).wrapping_mul(0x0100_0000_01b3))
}
