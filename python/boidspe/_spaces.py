"""What every environment here shares: the spaces of an agent, the outcome codes, and the seed
of the run that a reset starts."""

from __future__ import annotations

import numpy as np
from gymnasium import spaces

from . import _core

# Outcome code → (name, truncated): physics' outcomes (capture, timeout, crash, …).
OUTCOMES = {code: _core.outcome(code) for code in range(1, 6)}


def observation_space(info: dict) -> spaces.Box:
    """An agent's observation: the actor's (docs/learner-protocol.md), unbounded float32."""
    return spaces.Box(-np.inf, np.inf, (info["obs_dim"],), np.float32)


def action_space(info: dict) -> spaces.Box:
    """An agent's action: the actor's outputs in [-1, 1] (`[learner] action`: a velocity, or the
    paper's direction and speed), capped as an actor's are before they fly."""
    return spaces.Box(-1.0, 1.0, (info["action_dim"],), np.float32)


class Seeds:
    """The seed of each run a reset starts: the given one, else the scenario's for the first run
    and then `derive_seed(last given, k)` for the k-th run after it."""

    def __init__(self, scenario_seed: int):
        self._base = scenario_seed
        self._since = 0

    def next(self, seed: int | None) -> int:
        if seed is not None:
            self._base, self._since = int(seed), 0
        else:
            self._since += 1
        return self._base if self._since == 0 else _core.derive_seed(self._base, self._since)
