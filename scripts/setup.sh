#!/usr/bin/env bash
# Installs what the build needs on a fresh machine: a Rust toolchain (cargo) is assumed; nothing
# else is required today. Safe to run again.
set -euo pipefail
if ! command -v cargo >/dev/null 2>&1; then
  echo "setup: cargo not found; install Rust (https://rustup.rs) and run this again" >&2
  exit 1
fi
