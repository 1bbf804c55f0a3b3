"""A Gymnasium env: one arena of a run whose single external agent Python drives."""

from __future__ import annotations

import os

import gymnasium
import numpy as np

from ._arena import OneArena
from ._spaces import action_space, observation_space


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
        options = dict(runs_dir=runs_dir, orchestrator=orchestrator, startup_timeout_s=startup_timeout_s)
        self._arena = OneArena(scenario, options)
        self.info = self._arena.info
        if len(self.info["agents"]) != 1:
            names = ", ".join(a[0] for a in self.info["agents"])
            raise ValueError(f"{self._arena.scenario}: its external brain drives {names}; an env drives one agent (use make_parallel)")
        self.observation_space = observation_space(self.info)
        self.action_space = action_space(self.info)

    @property
    def run_dir(self):
        return self._arena.run_dir

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        return self._arena.reset(seed)[0], {}

    def step(self, action):
        action = np.asarray(action)
        if action.shape != self.action_space.shape:
            raise ValueError(f"action of shape {action.shape}; expected {self.action_space.shape}")
        frame, ended = self._arena.step(action[None, :])
        reward = float(frame.reward[0, 0])
        if ended is None:
            return frame.obs[0, 0], reward, False, False, {}
        name, cut = ended
        return frame.final_obs[0, 0], reward, not cut, cut, {"outcome": name}

    def close(self):
        self._arena.close()
