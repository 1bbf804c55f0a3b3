"""One arena played episode by episode, as the single env and the parallel env play it: the
run restarted when a reset asks for it, and the next episode's first observation kept from the
tick that ended the last one until the reset that hands it out."""

from __future__ import annotations

import os

import numpy as np
from gymnasium.error import ResetNeeded

from . import _core
from ._run import ClosedError, Frame, Run
from ._spaces import OUTCOMES, Seeds


class OneArena:
    def __init__(self, scenario: str | os.PathLike, options: dict):
        self.scenario = os.fspath(scenario)
        self.info = _core.describe(self.scenario, 1)
        self._options = options
        self._seeds = Seeds(self.info["seed"])
        self._run: Run | None = None
        self._next: np.ndarray | None = None
        self._closed = False

    @property
    def run_dir(self):
        return None if self._run is None else self._run.run_dir

    def check_open(self) -> None:
        if self._closed:
            raise ClosedError("the environment is closed")

    def reset(self, seed: int | None) -> np.ndarray:
        """The first observations (agents, obs_dim) of an episode: the next one, already
        simulated, after an episode ended; else those of a run (re)started with `seed`'s."""
        self.check_open()
        if self._run is None or seed is not None or self._next is None:
            if self._run is not None:
                self._run.close()
            self._run = Run(self.scenario, arenas=1, seed=self._seeds.next(seed), **self._options)
            self._next = self._run.frame().obs[0]
        obs, self._next = self._next, None
        return obs

    def step(self, actions: np.ndarray) -> tuple[Frame, tuple[str, bool] | None]:
        """Flies `actions` (agents, action_dim) for a tick: the frame, and how the episode ended
        (its outcome and whether that was a truncation; None while it goes on). Where it ended,
        the frame's `final_obs` is what to return."""
        self.check_open()
        if self._run is None or self._next is not None:
            raise ResetNeeded("call reset() before step(): " + ("no run yet" if self._run is None else "the episode ended"))
        self._run.act(actions[None])
        frame = self._run.frame()
        if not frame.ended[0]:
            return frame, None
        self._next = frame.obs[0]
        return frame, OUTCOMES[int(frame.ended[0])]

    def close(self) -> None:
        self._closed = True
        if self._run is not None:
            self._run.close()
            self._run = None
