#!/usr/bin/env bash
# Installs what the build and the tests need on a fresh machine: a Rust toolchain (cargo) is
# assumed; the Python environment (.venv: the Python learner's iceoryx2 bindings, pinned to the
# crate's version, and numpy; the boidspe package of python/ with Gymnasium, PettingZoo and
# pytest) is made here. Safe to run again.
# `--pybullet` also installs PyBullet into .venv, for the benchmark's optional side-by-side row
# (benches/pybullet/cf2x_rate.py); neither the build nor the tests need it. `--sb3` installs
# Stable-Baselines3 and torch (a few GB) for examples/sb3 and examples/cleanrl_sac.py.
set -euo pipefail
cd "$(dirname "$0")/.."
pybullet=0
sb3=0
for arg in "$@"; do
  case "$arg" in
    --pybullet) pybullet=1 ;;
    --sb3) sb3=1 ;;
    *) echo "setup: unknown option $arg (known: --pybullet, --sb3)" >&2; exit 2 ;;
  esac
done
if ! command -v cargo >/dev/null 2>&1; then
  echo "setup: cargo not found; install Rust (https://rustup.rs) and run this again" >&2
  exit 1
fi
if ! .venv/bin/python -c "import iceoryx2, numpy" >/dev/null 2>&1; then
  if ! command -v python3 >/dev/null 2>&1; then
    echo "setup: python3 not found; the Python learner (examples/python-learner) needs Python ≥ 3.11" >&2
    exit 1
  fi
  python3 -m venv .venv
  .venv/bin/pip install --quiet -r examples/python-learner/requirements.txt
fi
# The Python environments (python/: Gymnasium and PettingZoo over the pipeline) and their tests'
# runner, where they are not installed yet (./scripts/test.sh reinstalls them, so that they bind
# the Rust of the checkout).
if ! .venv/bin/python -c "import boidspe, pytest" >/dev/null 2>&1; then
  .venv/bin/pip install --quiet "./python[test]"
fi
if [ $pybullet = 1 ] && ! .venv/bin/python -c "import pybullet" >/dev/null 2>&1; then
  .venv/bin/pip install --quiet -r benches/pybullet/requirements.txt
fi
if [ $sb3 = 1 ] && ! .venv/bin/python -c "import stable_baselines3, torch" >/dev/null 2>&1; then
  .venv/bin/pip install --quiet -r examples/sb3/requirements.txt
fi
