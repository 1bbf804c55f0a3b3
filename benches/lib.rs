//! Benchmarks live in `benches/`; run them with `cargo bench -p boidspe-benches`.
