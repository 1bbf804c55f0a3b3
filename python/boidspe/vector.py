"""A Gymnasium vector env: one sub-env per arena of a run whose single external agent Python
drives (`brain = "external"`)."""

from __future__ import annotations

import os

import numpy as np
from gymnasium.error import ResetNeeded
from gymnasium.vector import AutoresetMode
from gymnasium.vector import VectorEnv as GymVectorEnv
from gymnasium.vector.utils import batch_space

from . import _core
from ._run import ClosedError, Run
from ._spaces import OUTCOMES, Seeds, action_space, observation_space


class VectorEnv(GymVectorEnv):
    """Every arena of `orchestrator up scenario` as a sub-env, Python the brain of its external
    agent.

    Autoreset is Gymnasium's same-step mode, because that is what the simulation does: the tick
    that ends an arena's episode starts its next one, so `step` returns the next episode's first
    observation, and `infos["final_obs"][i]` / `infos["final_info"][i]` (masked by
    `infos["_final_obs"]`) hold where episode i ended and how (`outcome`: capture, timeout, crash,
    out_of_bounds, reached). A timeout is truncated, every other end terminated.

    `reset(seed=s)` (re)starts the run with seed s: its episodes are those of `orchestrator up`
    with that seed, given the same actions. An unseeded reset after the first starts the run
    with the next seed of that stream. Runs go to `runs_dir` as `orchestrator up` writes them.
    """

    metadata = {"autoreset_mode": AutoresetMode.SAME_STEP}

    def __init__(
        self,
        scenario: str | os.PathLike,
        num_envs: int | None = None,
        *,
        runs_dir: str | os.PathLike = "runs",
        orchestrator: str | os.PathLike | None = None,
        startup_timeout_s: float = 60.0,
    ):
        self._scenario = os.fspath(scenario)
        info = _core.describe(self._scenario, num_envs)
        if len(info["agents"]) != 1:
            names = ", ".join(a[0] for a in info["agents"])
            raise ValueError(f"{self._scenario}: its external brain drives {names}; a vector env drives one agent (use make_parallel)")
        self.info = info
        self.num_envs = info["arenas"]
        self.single_observation_space = observation_space(info)
        self.single_action_space = action_space(info)
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self._options = dict(runs_dir=runs_dir, orchestrator=orchestrator, startup_timeout_s=startup_timeout_s)
        self._seeds = Seeds(info["seed"])
        self._run: Run | None = None

    @property
    def run_dir(self):
        """The directory of the run in progress (its episodes.csv, stages.log)."""
        return None if self._run is None else self._run.run_dir

    def reset(self, *, seed=None, options=None):
        if self.closed:
            raise ClosedError("the environment is closed")
        super().reset(seed=seed)
        if self._run is not None:
            self._run.close()
            self._run = None
        self._run = Run(self._scenario, arenas=self.num_envs, seed=self._seeds.next(seed), **self._options)
        frame = self._run.frame()
        return frame.obs[:, 0], {}

    def step(self, actions):
        if self.closed:
            raise ClosedError("the environment is closed")
        if self._run is None:
            raise ResetNeeded("call reset() before step()")
        actions = np.asarray(actions)
        if actions.shape != self.action_space.shape:
            raise ValueError(f"actions of shape {actions.shape}; expected {self.action_space.shape}")
        self._run.act(actions[:, None, :])
        frame = self._run.frame()
        terminations = np.zeros(self.num_envs, np.bool_)
        truncations = np.zeros(self.num_envs, np.bool_)
        infos: dict = {}
        for i in np.flatnonzero(frame.ended):
            name, cut = OUTCOMES[int(frame.ended[i])]
            (truncations if cut else terminations)[i] = True
            final = {"final_obs": frame.final_obs[i, 0], "final_info": {"outcome": name, "episode": int(frame.episode[i]) - 1}}
            infos = self._add_info(infos, final, int(i))
        return frame.obs[:, 0], frame.reward[:, 0].astype(np.float64), terminations, truncations, infos

    def close_extras(self, **kwargs):
        if self._run is not None:
            self._run.close()
            self._run = None
