#!/usr/bin/env bash
# Every test of the workspace, in the release profile, then the Python environments' (pytest):
# the end-to-end tests run the orchestrator, which starts physics, policy and controller from
# beside itself, so every binary is built first,
# and the Zenoh link of runs split across hosts (tests/tests/pipeline/cross_host.rs; its first build takes
# minutes). One profile for the tests, `orchestrator up`, the benchmarks and the result scripts,
# so that the heavy dependencies build once.
#   ./scripts/test.sh [cargo test arguments]   every test
#   ./scripts/test.sh --quick                  the unit tests and the in-process pipeline
set -euo pipefail
cd "$(dirname "$0")/.."
./scripts/setup.sh
if [ "${1:-}" = "--quick" ]; then
    shift
    cargo test --release --workspace --lib --bins "$@"
    exec cargo test --release -p boidspe-tests --test in_process "$@"
fi
cargo build --release --workspace --bins
cargo build --release -p boidspe-link --features zenoh
# maturin rebuilds the extension where the Rust it binds changed (seconds where nothing did).
.venv/bin/pip install --quiet "./python[test]"
status=0
cargo test --release --workspace --no-fail-fast "$@" || status=$?
# The Python environments' tests (python/tests): they start the binaries built above.
.venv/bin/python -m pytest python/tests -q || status=$?
exit $status
