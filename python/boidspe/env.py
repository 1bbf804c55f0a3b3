"""A Gymnasium env: one arena of a run whose single external agent Python drives."""

from __future__ import annotations

import os

import gymnasium
import numpy as np
from gymnasium.error import ResetNeeded

from . import _core
from ._run import ClosedError, Run
from ._spaces import OUTCOMES, Seeds, action_space, observation_space


class Env(gymnasium.Env):
    """One arena of `orchestrator up scenario`, Python the brain of its external agent.

    The simulation starts an arena's next episode on the tick that ends one: `step` returns the
    ended episode's last observation, and the `reset()` after it hands out the next episode's
    first, already simulated. A reset with a seed, or one in the middle of an episode, (re)starts
    the run (see `VectorEnv` for the seeds); that takes a moment, as `orchestrator up` does.
    """

    metadata = {"render_modes": []}

    def __init__(
        self,
        scenario: str | os.PathLike,
        *,
        runs_dir: str | os.PathLike = "runs",
        orchestrator: str | os.PathLike | None = None,
        startup_timeout_s: float = 60.0,
    ):
        self._scenario = os.fspath(scenario)
        info = _core.describe(self._scenario, 1)
        if len(info["agents"]) != 1:
            names = ", ".join(a[0] for a in info["agents"])
            raise ValueError(f"{self._scenario}: its external brain drives {names}; an env drives one agent (use make_parallel)")
        self.info = info
        self.observation_space = observation_space(info)
        self.action_space = action_space(info)
        self._options = dict(runs_dir=runs_dir, orchestrator=orchestrator, startup_timeout_s=startup_timeout_s)
        self._seeds = Seeds(info["seed"])
        self._run: Run | None = None
        self._next: np.ndarray | None = None
        self._closed = False

    @property
    def run_dir(self):
        return None if self._run is None else self._run.run_dir

    def reset(self, *, seed=None, options=None):
        if self._closed:
            raise ClosedError("the environment is closed")
        super().reset(seed=seed)
        if self._run is None or seed is not None or self._next is None:
            if self._run is not None:
                self._run.close()
            self._run = Run(self._scenario, arenas=1, seed=self._seeds.next(seed), **self._options)
            self._next = self._run.frame().obs[0, 0]
        obs, self._next = self._next, None
        return obs, {}

    def step(self, action):
        if self._closed:
            raise ClosedError("the environment is closed")
        if self._run is None or self._next is not None:
            raise ResetNeeded("call reset() before step(): " + ("no run yet" if self._run is None else "the episode ended"))
        action = np.asarray(action)
        if action.shape != self.action_space.shape:
            raise ValueError(f"action of shape {action.shape}; expected {self.action_space.shape}")
        self._run.act(action[None, None, :])
        frame = self._run.frame()
        reward = float(frame.reward[0, 0])
        if not frame.ended[0]:
            return frame.obs[0, 0], reward, False, False, {}
        name, cut = OUTCOMES[int(frame.ended[0])]
        self._next = frame.obs[0, 0]
        return frame.final_obs[0, 0], reward, not cut, cut, {"outcome": name}

    def close(self):
        self._closed = True
        if self._run is not None:
            self._run.close()
            self._run = None
