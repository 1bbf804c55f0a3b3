"""One run of `orchestrator up` that this process starts and drives as its external brain.

The orchestrator runs in a session of its own, so that a Ctrl-C reaches Python only (as a
KeyboardInterrupt from the wait for a frame) and the run is stopped by `close`; if this process
dies however it dies, the orchestrator hears of it from the kernel (it asked for SIGTERM on its
parent's death), stops every stage and removes the run's shared memory.
"""

from __future__ import annotations

import itertools
import os
import shutil
import signal
import subprocess
import tempfile
import time
import weakref
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from . import _core

# How long `close` gives the orchestrator at each rung: SIGINT (it stops its stages and cleans
# up, as after a Ctrl-C), then SIGTERM, then SIGKILL followed by `orchestrator clean`.
STOP_LADDER_S = (20.0, 5.0)
# How long a stopped run's orchestrator may take to exit before its failure is read back.
EXIT_WAIT_S = 15.0
# Exit status of an orchestrator stopped by SIGINT.
EXIT_INTERRUPTED = 130

_run_numbers = itertools.count()


class StageError(RuntimeError):
    """A process of the run failed or the run stopped under its program; the message says which,
    as the orchestrator reported it."""


class ClosedError(RuntimeError):
    """The environment was used after `close()`."""


def find_orchestrator(explicit: str | os.PathLike | None = None) -> Path:
    """The `orchestrator` binary: `explicit`, else `$BOIDSPE_ORCHESTRATOR`, else the release
    build of the checkout this package was built from, else one on `PATH`."""
    candidates = [explicit, os.environ.get("BOIDSPE_ORCHESTRATOR"), _core.BUILT_ORCHESTRATOR, shutil.which("orchestrator")]
    for candidate in candidates:
        if candidate and Path(candidate).is_file():
            return Path(candidate)
    if explicit or os.environ.get("BOIDSPE_ORCHESTRATOR"):
        raise FileNotFoundError(f"orchestrator not found at {explicit or os.environ['BOIDSPE_ORCHESTRATOR']}")
    raise FileNotFoundError(
        f"orchestrator not found: build it with `cargo build --release --workspace` (expected at "
        f"{_core.BUILT_ORCHESTRATOR}), or pass orchestrator=... or set BOIDSPE_ORCHESTRATOR"
    )


@dataclass
class Frame:
    """One tick of the run as the external brain sees it: per arena and driven agent."""

    tick: int
    obs: np.ndarray  # float32 (arenas, agents, obs_dim)
    reward: np.ndarray  # float32 (arenas, agents)
    ended: np.ndarray  # uint32 (arenas,): the outcome code of the episode this tick ended, or 0
    final_obs: np.ndarray  # float32 (arenas, agents, obs_dim): where ended episodes ended
    episode: np.ndarray  # uint32 (arenas,): the episode `obs` belongs to


def _stop(proc: subprocess.Popen, exe: Path, scratch: str, run_dir: Path) -> None:
    """Stops the run's orchestrator by the ladder, keeps its log in the run directory and
    removes the scratch directory. A module function, so that the finalizer holds no env."""
    if proc.poll() is None:
        for sig, wait_s in zip((signal.SIGINT, signal.SIGTERM), STOP_LADDER_S):
            try:
                proc.send_signal(sig)
                proc.wait(wait_s)
                break
            except subprocess.TimeoutExpired:
                continue
        else:
            proc.kill()
            proc.wait()
            subprocess.run([str(exe), "clean", "--min-age-s", "0"], capture_output=True, check=False)
    log = Path(scratch) / "orchestrator.log"
    if log.is_file() and run_dir.is_dir():
        shutil.copyfile(log, run_dir / "orchestrator.log")
    shutil.rmtree(scratch, ignore_errors=True)


class Run:
    """`orchestrator up` of `scenario` with this process as the brain of its external teams."""

    def __init__(
        self,
        scenario: str | os.PathLike,
        *,
        arenas: int | None = None,
        seed: int | None = None,
        runs_dir: str | os.PathLike = "runs",
        orchestrator: str | os.PathLike | None = None,
        startup_timeout_s: float = 60.0,
    ):
        self._exe = find_orchestrator(orchestrator)
        text = _core.prepare(os.fspath(scenario), arenas, seed)
        info = _core.describe(os.fspath(scenario), arenas)
        safe = "".join(c if c.isalnum() or c in "-_" else "_" for c in info["name"])
        self.run_id = f"{safe}-py{os.getpid()}-{next(_run_numbers)}-{int(time.time())}"
        runs_dir = Path(runs_dir)
        runs_dir.mkdir(parents=True, exist_ok=True)
        self.run_dir = runs_dir / self.run_id
        self._scratch = tempfile.mkdtemp(prefix="boidspe-")
        request = Path(self._scratch) / "scenario.toml"
        request.write_text(text)
        with open(Path(self._scratch) / "orchestrator.log", "wb") as log:
            self._proc = subprocess.Popen(
                [str(self._exe), "up", str(request), "--runs-dir", str(runs_dir), "--run-id", self.run_id],
                stdin=subprocess.DEVNULL,
                stdout=log,
                stderr=subprocess.STDOUT,
                start_new_session=True,
            )
        self._finalizer = weakref.finalize(self, _stop, self._proc, self._exe, self._scratch, self.run_dir)
        self._brain = None
        try:
            self._brain = _core.Brain.attach(self.run_id, str(self.run_dir), startup_timeout_s, self._check)
        except BaseException:
            self.close()
            raise
        self.arenas = info["arenas"]
        self.agents = len(info["agents"])
        self.obs_dim = info["obs_dim"]
        self.action_dim = info["action_dim"]

    @property
    def closed(self) -> bool:
        return self._brain is None

    def _log_tail(self) -> str:
        log = Path(self._scratch) / "orchestrator.log"
        try:
            lines = log.read_text(errors="replace").splitlines()
        except OSError:
            return ""
        errors = [line for line in lines if line.startswith(("error:", "the stages' log:"))]
        return "; ".join(errors or lines[-3:])

    def _check(self) -> None:
        """Raises StageError once the orchestrator has exited (the wait for a frame asks)."""
        code = self._proc.poll()
        if code is not None:
            raise StageError(f"the run's orchestrator exited with status {code}: {self._log_tail()}")

    def _failed(self) -> StageError:
        """The run stopped under us: what its orchestrator says of why, once it has exited."""
        try:
            self._proc.wait(EXIT_WAIT_S)
        except subprocess.TimeoutExpired:
            pass
        code = self._proc.poll()
        return StageError(f"the run stopped (orchestrator status {code}): {self._log_tail()}")

    def frame(self) -> Frame:
        """Waits for the next frame."""
        if self._brain is None:
            raise ClosedError("the environment is closed")
        shape = (self.arenas, self.agents)
        obs = np.empty((*shape, self.obs_dim), np.float32)
        reward = np.empty(shape, np.float32)
        ended = np.empty(self.arenas, np.uint32)
        final_obs = np.zeros((*shape, self.obs_dim), np.float32)
        episode = np.empty(self.arenas, np.uint32)
        try:
            tick = self._brain.next_frame(obs, reward, ended, final_obs, episode, self._check)
        except _core.RunStopped:
            raise self._failed() from None
        return Frame(tick, obs, reward, ended, final_obs, episode)

    def act(self, actions: np.ndarray) -> None:
        """Publishes the actions, (arenas, agents, action_dim), of the frame last read."""
        if self._brain is None:
            raise ClosedError("the environment is closed")
        expected = (self.arenas, self.agents, self.action_dim)
        actions = np.asarray(actions)
        if actions.shape != expected:
            raise ValueError(f"actions of shape {actions.shape}; expected {expected}")
        try:
            self._brain.act(np.ascontiguousarray(actions, dtype=np.float32))
        except _core.RunStopped:
            raise self._failed() from None

    def close(self) -> None:
        """Leaves the run and stops it; safe to call again."""
        if self._brain is not None:
            self._brain.close()
            self._brain = None
        self._finalizer()
