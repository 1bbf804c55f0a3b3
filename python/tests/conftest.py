"""Shared fixtures: the repository's scenarios, a runs directory per test, and the shared memory
left by a run (none, once it is over)."""

import subprocess
import time
from pathlib import Path

import pytest

import boidspe
from boidspe import _core

REPO = Path(__file__).resolve().parents[2]
SLOW_1V1 = REPO / "scenarios" / "python-1v1-slow.toml"
FOUR_V_ONE = REPO / "scenarios" / "python-4v1.toml"


@pytest.fixture
def runs(tmp_path):
    return tmp_path / "runs"


def shared_memory_left(run_id, within_s=10.0):
    """The files of run `run_id`'s iceoryx2 domain once its processes have had `within_s` to
    leave (an empty list is what a clean end leaves)."""
    deadline = time.monotonic() + within_s
    while (files := _core.shared_memory_files(run_id)) and time.monotonic() < deadline:
        time.sleep(0.05)
    return files


def processes_of(run_id):
    """The pids of processes whose command line names run `run_id` (its orchestrator and
    stages)."""
    out = subprocess.run(["pgrep", "-f", f"run-id {run_id}"], capture_output=True, text=True)
    return [int(pid) for pid in out.stdout.split()]


def wait_gone(run_id, within_s=20.0):
    deadline = time.monotonic() + within_s
    while processes_of(run_id) and time.monotonic() < deadline:
        time.sleep(0.05)
    return processes_of(run_id)


def orchestrator():
    return boidspe.find_orchestrator()
