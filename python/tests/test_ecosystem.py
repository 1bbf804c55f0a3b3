"""The ecosystem's own checks: Gymnasium's env checker and PettingZoo's parallel API test."""

import warnings

import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env
from pettingzoo.test import parallel_api_test

import boidspe

from conftest import FOUR_V_ONE, SLOW_1V1


def test_gymnasium_s_check_env_passes_on_one_sub_env(runs):
    env = boidspe.make(SLOW_1V1, runs_dir=runs)
    with warnings.catch_warnings():
        # The observation is unbounded (relative positions in 2 cm units): the checker says so.
        warnings.filterwarnings("ignore", message=".*infinity.*")
        check_env(env, skip_render_check=True)
    env.close()


def test_pettingzoo_s_parallel_api_test_passes_on_four_pursuers(runs):
    env = boidspe.make_parallel(FOUR_V_ONE, runs_dir=runs)
    assert env.possible_agents == ["pursuer_0", "pursuer_1", "pursuer_2", "pursuer_3"]
    obs, _ = env.reset(seed=5)
    assert all(o.shape == (5 * 13 + 2,) and o.dtype == np.float32 for o in obs.values())
    parallel_api_test(env, num_cycles=1000)
    env.close()
    with pytest.raises(boidspe.ClosedError):
        env.step({a: np.zeros(3, np.float32) for a in env.possible_agents})
