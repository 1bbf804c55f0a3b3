"""Nothing is left behind however a Python program ends, a stage that dies is named, and bad
actions never reach physics."""

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

import boidspe
from boidspe._run import Run

from conftest import SLOW_1V1, orchestrator, processes_of, shared_memory_left, wait_gone

DRIVER = Path(__file__).with_name("driver.py")


class Driver:
    """driver.py run as `how`. Its stderr goes to a file, not a pipe: a pipe nobody reads until
    the program exits would block the program's writes once full, and with them its exit. With
    faulthandler on, `wait` dumps the program's stack into that file before failing on a timeout."""

    def __init__(self, how, runs):
        runs.mkdir(parents=True, exist_ok=True)
        self.log = runs / f"driver-{how}.stderr"
        with open(self.log, "w") as err:
            self.proc = subprocess.Popen(
                [sys.executable, "-X", "faulthandler", str(DRIVER), how, str(runs)],
                stdout=subprocess.PIPE,
                stderr=err,
                text=True,
            )
        line = self.proc.stdout.readline().split()
        assert line, self.stderr()
        self.run_id = line[0]

    def stderr(self):
        return self.log.read_text(errors="replace")

    def wait(self, timeout_s=60):
        try:
            return self.proc.wait(timeout_s)
        except subprocess.TimeoutExpired:
            self.proc.send_signal(signal.SIGABRT)
            self.proc.wait(10)
            pytest.fail(f"driver.py did not exit within {timeout_s} s; its stderr:\n{self.stderr()}")


def test_close_stops_every_stage_and_leaves_no_shared_memory(runs):
    env = boidspe.make_vec(SLOW_1V1, num_envs=2, runs_dir=runs)
    env.reset(seed=1)
    run_id = env._run.run_id
    assert len(processes_of(run_id)) >= 4, "orchestrator, physics, controller and the evader's policy"
    env.step(env.action_space.sample())
    env.close()
    assert processes_of(run_id) == []
    assert shared_memory_left(run_id) == []
    env.close()
    with pytest.raises(boidspe.ClosedError):
        env.step(env.action_space.sample())
    with pytest.raises(boidspe.ClosedError):
        env.reset()
    assert (runs / run_id / "orchestrator.log").is_file()


def test_a_program_that_raises_leaves_nothing_behind(runs):
    driver = Driver("raise", runs)
    assert driver.wait() == 1
    assert "the program fails" in driver.stderr()
    assert wait_gone(driver.run_id) == []
    assert shared_memory_left(driver.run_id) == []


def test_ctrl_c_stops_the_program_and_its_run(runs):
    driver = Driver("forever", runs)
    time.sleep(0.5)
    driver.proc.send_signal(signal.SIGINT)
    driver.wait()
    assert "KeyboardInterrupt" in driver.stderr()
    assert wait_gone(driver.run_id) == []
    assert shared_memory_left(driver.run_id) == []


def test_a_killed_program_s_run_ends_and_clean_removes_what_it_held(runs):
    driver = Driver("forever", runs)
    time.sleep(0.5)
    driver.proc.kill()
    driver.wait()
    # The orchestrator hears of its parent's death from the kernel and stops the run.
    assert wait_gone(driver.run_id) == []
    out = subprocess.run([str(orchestrator()), "clean", "--min-age-s", "0"], capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    assert shared_memory_left(driver.run_id) == []


def test_a_stage_that_dies_raises_an_error_naming_it(runs):
    env = boidspe.make_vec(SLOW_1V1, num_envs=2, runs_dir=runs)
    env.reset(seed=1)
    run_id = env._run.run_id
    physics = subprocess.run(["pgrep", "-f", f"physics .*run-id {run_id}"], capture_output=True, text=True)
    os.kill(int(physics.stdout.split()[0]), signal.SIGKILL)
    with pytest.raises(boidspe.StageError, match="`physics`"):
        for _ in range(10_000):
            env.step(env.action_space.sample())
    env.close()
    assert wait_gone(run_id) == []
    assert shared_memory_left(run_id) == []


def test_a_wrong_or_non_finite_action_is_refused_and_nothing_reaches_physics(runs):
    run = Run(SLOW_1V1, arenas=2, seed=1, runs_dir=runs)
    frame = run.frame()
    good = np.zeros((2, 1, 3), np.float32)
    with pytest.raises(ValueError, match=r"shape \(2, 3\)"):
        run.act(np.zeros((2, 3), np.float32))
    bad = good.copy()
    bad[1, 0, 2] = np.nan
    with pytest.raises(ValueError, match="action 2 of agent 0 in arena 1 is NaN"):
        run.act(bad)
    bad[1, 0, 2] = np.inf
    with pytest.raises(ValueError, match="inf"):
        run.act(bad)
    # Nothing of the refused actions was published: the frame still waits for its actions, and
    # the next frame is the tick after it.
    run.act(good)
    assert run.frame().tick == frame.tick + 1
    run.close()
    with pytest.raises(boidspe.ClosedError):
        run.frame()
