#!/usr/bin/env bash
# Builds and runs every test of the workspace (unit, integration, end-to-end).
set -euo pipefail
cd "$(dirname "$0")/.."
./scripts/setup.sh
cargo test --workspace --no-fail-fast "$@"
