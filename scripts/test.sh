#!/usr/bin/env bash
# Builds every binary of the workspace (the end-to-end tests run the orchestrator, which starts
# physics, policy and controller from beside itself), then runs every test.
set -euo pipefail
cd "$(dirname "$0")/.."
./scripts/setup.sh
cargo build --workspace --bins
cargo test --workspace --no-fail-fast "$@"
