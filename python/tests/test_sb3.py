"""The Stable-Baselines3 wrapper, where SB3 is installed (`./scripts/setup.sh --sb3`)."""

import numpy as np
import pytest

pytest.importorskip("stable_baselines3")

from stable_baselines3 import SAC  # noqa: E402

from boidspe.sb3 import make_sb3_vec  # noqa: E402

from conftest import SLOW_1V1  # noqa: E402


def test_sb3_sees_each_episode_end_with_its_terminal_observation(runs):
    env = make_sb3_vec(SLOW_1V1, num_envs=4, runs_dir=runs)
    env.seed(5)
    obs = env.reset()
    assert obs.shape == (4, 28)
    ends = 0
    for _ in range(481):
        env.step_async(np.zeros((4, 3), np.float32))
        obs, rewards, dones, infos = env.step_wait()
        for i in np.flatnonzero(dones):
            assert infos[i]["terminal_observation"].shape == (28,)
            assert infos[i]["TimeLimit.truncated"] == (infos[i]["outcome"] == "timeout")
            ends += 1
    assert ends >= 4
    env.close()


def test_sac_learns_through_it_for_a_few_updates(runs):
    env = make_sb3_vec(SLOW_1V1, num_envs=2, runs_dir=runs)
    model = SAC("MlpPolicy", env, learning_starts=64, batch_size=32, seed=1, policy_kwargs={"net_arch": [16, 16]})
    model.learn(total_timesteps=256)
    actions, _ = model.predict(env.reset(), deterministic=True)
    assert actions.shape == (2, 3) and np.all(np.abs(actions) <= 1)
    env.close()
