"""The vector env: its spaces, same-step autoreset, and seeds that reproduce `orchestrator up`."""

import csv
import subprocess

import numpy as np
import pytest
import tomllib

import boidspe

from conftest import REPO, SLOW_1V1, orchestrator


def episodes(run_dir):
    with open(run_dir / "episodes.csv") as f:
        return list(csv.DictReader(f))


def test_an_episode_ends_with_its_final_obs_and_the_next_one_begins_on_the_same_step(runs):
    env = boidspe.make_vec(SLOW_1V1, num_envs=4, runs_dir=runs)
    assert (env.num_envs, env.single_observation_space.shape, env.single_action_space.shape) == (4, (28,), (3,))
    obs, _ = env.reset(seed=11)
    assert obs.shape == (4, 28) and obs.dtype == np.float32
    ended = 0
    # 10 s episodes at 48 Hz: every arena's first one ends within 480 steps.
    for _ in range(481):
        previous = obs
        obs, rewards, terminated, truncated, infos = env.step(env.action_space.sample())
        assert rewards.shape == (4,) and terminated.dtype == np.bool_
        done = terminated | truncated
        if done.any():
            assert set(np.flatnonzero(infos["_final_obs"])) == set(np.flatnonzero(done))
            for i in np.flatnonzero(done):
                final = infos["final_obs"][i]
                assert final.shape == (28,)
                outcome = infos["final_info"]["outcome"][i]
                assert truncated[i] == (outcome == "timeout"), outcome
                # The next episode's first observation: its time feature is back to 0.
                assert obs[i, -1] == 0.0 and final[-1] > 0.0 and previous[i, -1] > 0.0
            ended += int(done.sum())
    assert ended >= 4
    env.close()


def test_a_seed_plays_the_episodes_of_orchestrator_up_with_that_seed(runs, tmp_path):
    """Zero actions from Python fly as the hover brain does: the two runs' episodes match."""
    env = boidspe.make_vec(SLOW_1V1, num_envs=3, runs_dir=runs)
    env.reset(seed=42)
    run_dir = env.run_dir
    finished = np.zeros(3, int)
    while finished.min() < 2:
        _, _, terminated, truncated, _ = env.step(np.zeros((3, 3), np.float32))
        finished += terminated | truncated
    env.close()
    played = {(r["arena"], r["episode"]): r for r in episodes(run_dir)}

    text = SLOW_1V1.read_text().replace('brain = "external"', 'brain = "hover"')
    text = text.replace("seed = 3", "seed = 42").replace("count = 8", "count = 3")
    text = text.replace("[run]\n", "[run]\nepisodes = 6\n")
    scenario = tmp_path / "hover.toml"
    scenario.write_text(text)
    assert tomllib.loads(text)["run"]["episodes"] == 6
    out = subprocess.run(
        [str(orchestrator()), "up", str(scenario), "--runs-dir", str(runs), "--run-id", "hover"],
        cwd=REPO, capture_output=True, text=True,
    )
    assert out.returncode == 0, out.stderr
    scripted = episodes(runs / "hover")
    assert len(scripted) == 6
    for row in scripted:
        assert played[(row["arena"], row["episode"])] == row


def test_an_unseeded_reset_starts_the_next_run_of_the_seed_s_stream(runs):
    env = boidspe.make_vec(SLOW_1V1, num_envs=2, runs_dir=runs)
    first, _ = env.reset(seed=9)
    again, _ = env.reset(seed=9)
    other, _ = env.reset()
    np.testing.assert_array_equal(first, again)
    assert not np.array_equal(first, other)
    env.close()


def test_bad_input_is_refused_with_what_is_wrong(runs, tmp_path):
    with pytest.raises(ValueError, match="no team has brain"):
        boidspe.make_vec(REPO / "scenarios" / "smoke.toml", runs_dir=runs)
    broken = tmp_path / "broken.toml"
    broken.write_text(SLOW_1V1.read_text().replace("max_speed = 0.5", "max_speed = 99.0"))
    with pytest.raises(ValueError, match=r"broken.toml:\d+: key `team\[0\].max_speed`"):
        boidspe.make_vec(broken, runs_dir=runs)
    with pytest.raises(ValueError, match="one agent"):
        boidspe.make_vec(REPO / "scenarios" / "python-4v1.toml", runs_dir=runs)
    with pytest.raises(ValueError, match="num_envs = 0"):
        boidspe.make_vec(SLOW_1V1, num_envs=0, runs_dir=runs)
