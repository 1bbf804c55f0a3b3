"""The vector env as a Stable-Baselines3 `VecEnv` (SB3 ≥ 2.0, installed by
`./scripts/setup.sh --sb3`; not a dependency of the package otherwise).

SB3 autoresets as the simulation does: the step that ends an arena's episode returns the next
episode's first observation, and that arena's info holds `terminal_observation` (where it ended),
`TimeLimit.truncated` (a timeout) and `outcome`.

    from boidspe.sb3 import make_sb3_vec
    env = make_sb3_vec("scenarios/python-1v1-slow.toml", num_envs=16)
    model = stable_baselines3.SAC("MlpPolicy", env)
"""

from __future__ import annotations

import numpy as np
from stable_baselines3.common.vec_env import VecEnv

from .vector import VectorEnv


class Sb3VecEnv(VecEnv):
    """`VectorEnv` behind SB3's `VecEnv` interface: one SB3 env per arena."""

    def __init__(self, env: VectorEnv):
        self.env = env
        super().__init__(env.num_envs, env.single_observation_space, env.single_action_space)
        self._actions: np.ndarray | None = None

    def reset(self):
        # SB3 gives every env its own seed (seed + index); the run takes one: the first's.
        seed = self._seeds[0]
        obs, _ = self.env.reset(seed=seed)
        self._reset_seeds()
        self._reset_options()
        return obs

    def step_async(self, actions: np.ndarray) -> None:
        self._actions = np.asarray(actions, dtype=np.float32)

    def step_wait(self):
        obs, rewards, terminated, truncated, infos = self.env.step(self._actions)
        dones = terminated | truncated
        per_env = [{} for _ in range(self.num_envs)]
        for i in np.flatnonzero(dones):
            per_env[i] = {
                "terminal_observation": infos["final_obs"][i],
                "TimeLimit.truncated": bool(truncated[i]),
                "outcome": infos["final_info"]["outcome"][i],
            }
        return obs, rewards.astype(np.float32), dones, per_env

    def close(self) -> None:
        self.env.close()

    def get_attr(self, attr_name, indices=None):
        return [getattr(self.env, attr_name)] * len(self._get_indices(indices))

    def set_attr(self, attr_name, value, indices=None):
        raise AttributeError(f"the arenas of one run share their attributes: cannot set {attr_name!r} per env")

    def env_method(self, method_name, *method_args, indices=None, **method_kwargs):
        raise AttributeError(f"the arenas of one run are not separate envs: no {method_name!r} per env")

    def env_is_wrapped(self, wrapper_class, indices=None):
        return [False] * len(self._get_indices(indices))


def make_sb3_vec(scenario, num_envs=None, **kwargs) -> Sb3VecEnv:
    """`boidspe.make_vec(scenario, num_envs, **kwargs)` as an SB3 `VecEnv`."""
    return Sb3VecEnv(VectorEnv(scenario, num_envs, **kwargs))
