"""A PettingZoo parallel env: the agents of one arena that Python drives (4v1: the four
pursuers, `pursuer_0` … `pursuer_3`)."""

from __future__ import annotations

import functools
import os

import numpy as np
from gymnasium.error import ResetNeeded
from pettingzoo import ParallelEnv as PettingZooParallelEnv

from ._arena import OneArena
from ._spaces import action_space, observation_space


class ParallelEnv(PettingZooParallelEnv):
    """One arena of `orchestrator up scenario`, Python the brain of every external agent, each
    with the actor's observation (from its own point of view) and action.

    An episode ends for every agent at once (capture, crash, timeout): `step` returns the last
    observations and `agents` empties; the `reset()` after it hands out the next episode's first
    observations, already simulated. Seeds and restarts are as in `Env`.
    """

    metadata = {"name": "boidspe_v0", "render_modes": []}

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
        self.possible_agents = [name for name, _uav, _role in self.info["agents"]]
        self.agents: list[str] = []
        self._observation_space = observation_space(self.info)
        self._action_space = action_space(self.info)

    @functools.lru_cache(maxsize=None)
    def observation_space(self, agent):
        self._known(agent)
        return self._observation_space

    @functools.lru_cache(maxsize=None)
    def action_space(self, agent):
        self._known(agent)
        return self._action_space

    def _known(self, agent):
        if agent not in self.possible_agents:
            raise KeyError(f"no agent {agent!r}: the agents are {self.possible_agents}")

    @property
    def run_dir(self):
        return self._arena.run_dir

    def reset(self, seed=None, options=None):
        obs = self._arena.reset(seed)
        self.agents = list(self.possible_agents)
        return {a: obs[j] for j, a in enumerate(self.agents)}, {a: {} for a in self.agents}

    def step(self, actions):
        self._arena.check_open()
        if not self.agents:
            raise ResetNeeded("call reset() before step()")
        if set(actions) != set(self.agents):
            raise ValueError(f"actions for {sorted(actions)}; expected one for each of {self.agents}")
        joint = np.stack([np.asarray(actions[a], dtype=np.float32) for a in self.agents])
        if joint.shape != (len(self.agents), *self._action_space.shape):
            raise ValueError(f"actions of shape {joint.shape[1:]}; expected {self._action_space.shape} each")
        frame, ended = self._arena.step(joint)
        agents = self.agents
        rewards = {a: float(frame.reward[0, j]) for j, a in enumerate(agents)}
        if ended is None:
            obs = {a: frame.obs[0, j] for j, a in enumerate(agents)}
            done = dict.fromkeys(agents, False)
            return obs, rewards, done, dict(done), {a: {} for a in agents}
        name, cut = ended
        self.agents = []
        return (
            {a: frame.final_obs[0, j] for j, a in enumerate(agents)},
            rewards,
            dict.fromkeys(agents, not cut),
            dict.fromkeys(agents, cut),
            {a: {"outcome": name} for a in agents},
        )

    def close(self):
        self._arena.close()
