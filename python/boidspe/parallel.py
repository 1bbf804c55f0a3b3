"""A PettingZoo parallel env: the agents of one arena that Python drives (4v1: the four
pursuers, `pursuer_0` … `pursuer_3`)."""

from __future__ import annotations

import functools
import os

import numpy as np
from gymnasium.error import ResetNeeded
from pettingzoo import ParallelEnv as PettingZooParallelEnv

from . import _core
from ._run import ClosedError, Run
from ._spaces import OUTCOMES, Seeds, action_space, observation_space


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
        self._scenario = os.fspath(scenario)
        info = _core.describe(self._scenario, 1)
        self.info = info
        self.possible_agents = [name for name, _uav, _role in info["agents"]]
        self.agents: list[str] = []
        self._observation_space = observation_space(info)
        self._action_space = action_space(info)
        self._options = dict(runs_dir=runs_dir, orchestrator=orchestrator, startup_timeout_s=startup_timeout_s)
        self._seeds = Seeds(info["seed"])
        self._run: Run | None = None
        self._next: np.ndarray | None = None
        self._closed = False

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
        return None if self._run is None else self._run.run_dir

    def reset(self, seed=None, options=None):
        if self._closed:
            raise ClosedError("the environment is closed")
        if self._run is None or seed is not None or self._next is None:
            if self._run is not None:
                self._run.close()
            self._run = Run(self._scenario, arenas=1, seed=self._seeds.next(seed), **self._options)
            self._next = self._run.frame().obs[0]
        obs, self._next = self._next, None
        self.agents = list(self.possible_agents)
        return {a: obs[j] for j, a in enumerate(self.agents)}, {a: {} for a in self.agents}

    def step(self, actions):
        if self._closed:
            raise ClosedError("the environment is closed")
        if self._run is None or not self.agents:
            raise ResetNeeded("call reset() before step()")
        unknown = set(actions) - set(self.agents)
        missing = set(self.agents) - set(actions)
        if unknown or missing:
            raise ValueError(f"actions for {sorted(actions)}; expected one for each of {self.agents}")
        joint = np.stack([np.asarray(actions[a], dtype=np.float32) for a in self.agents])
        if joint.shape != (len(self.agents), *self._action_space.shape):
            raise ValueError(f"actions of shape {joint.shape[1:]}; expected {self._action_space.shape} each")
        self._run.act(joint[None])
        frame = self._run.frame()
        agents = self.agents
        rewards = {a: float(frame.reward[0, j]) for j, a in enumerate(agents)}
        if not frame.ended[0]:
            obs = {a: frame.obs[0, j] for j, a in enumerate(agents)}
            done = dict.fromkeys(agents, False)
            return obs, rewards, done, dict(done), {a: {} for a in agents}
        name, cut = OUTCOMES[int(frame.ended[0])]
        obs = {a: frame.final_obs[0, j] for j, a in enumerate(agents)}
        self._next = frame.obs[0]
        self.agents = []
        return (
            obs,
            rewards,
            dict.fromkeys(agents, not cut),
            dict.fromkeys(agents, cut),
            {a: {"outcome": name} for a in agents},
        )

    def close(self):
        self._closed = True
        if self._run is not None:
            self._run.close()
            self._run = None
