#!/usr/bin/env bash
# Builds every binary of the workspace (the end-to-end tests run the orchestrator, which starts
# physics, policy and controller from beside itself) and the Zenoh link of runs split across
# hosts (tests/tests/cross_host.rs; Zenoh's first build takes ~7 minutes on 2 cores), then runs
# every test.
set -euo pipefail
cd "$(dirname "$0")/.."
./scripts/setup.sh
cargo build --workspace --bins
cargo build -p boidspe-link --features zenoh
cargo test --workspace --no-fail-fast "$@"
