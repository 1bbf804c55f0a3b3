//! No code: this crate exists for its `Cargo.toml` (see there). The uses below name its
//! dependencies, which is how `scripts/unused-deps.py` sees a dependency used.
use chacha20 as _;
use regex_syntax as _;
