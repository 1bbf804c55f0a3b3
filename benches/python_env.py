#!/usr/bin/env python3
"""Throughput through the Python environments (python/: boidspe), for benches/run.sh.

Environment steps per second with random actions (drawn beforehand, so that what is timed is
the environment) for the vector env of scenarios/python-1v1-slow.toml at 1 and 16 arenas and the
parallel env of scenarios/python-4v1.toml; beside them the same run with a policy process in
Python's place (the hover brain, `orchestrator up --timing`), whose difference per step is the
Python boundary's cost; and, where PyBullet is installed (`./scripts/setup.sh --pybullet`),
PyBullet doing gym-pybullet-drones' per-step work on the same drones (benches/pybullet), one world
of 2 (1v1) or 5 (4v1) drones per environment stepped one after the other, as a Gymnasium
SyncVectorEnv of gym-pybullet-drones envs would on one core.

Prints a Markdown table; `--json FILE` writes the figures there too.
    python benches/python_env.py [--quick] [--json FILE]
"""

import argparse
import json
import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

import boidspe

ROOT = Path(__file__).resolve().parents[1]
SLOW_1V1 = ROOT / "scenarios" / "python-1v1-slow.toml"
FOUR_V_ONE = ROOT / "scenarios" / "python-4v1.toml"
CONTROL_HZ = 48


def random_actions(shape, count=256, seed=0):
    return np.random.default_rng(seed).uniform(-1.0, 1.0, (count, *shape)).astype(np.float32)


def vector_rate(arenas, seconds, runs):
    """Vector steps per second of the 1v1 vector env at `arenas` arenas."""
    env = boidspe.make_vec(SLOW_1V1, num_envs=arenas, runs_dir=runs)
    env.reset(seed=1)
    actions = random_actions(env.action_space.shape)
    for k in range(CONTROL_HZ):
        env.step(actions[k % len(actions)])
    steps, start = 0, time.perf_counter()
    while time.perf_counter() - start < seconds:
        env.step(actions[steps % len(actions)])
        steps += 1
    rate = steps / (time.perf_counter() - start)
    env.close()
    return rate


def parallel_rate(seconds, runs):
    """Steps per second of the 4v1 parallel env (each step all four pursuers)."""
    env = boidspe.make_parallel(FOUR_V_ONE, runs_dir=runs)
    env.reset(seed=1)
    pool = random_actions((len(env.possible_agents), 3))

    def step(k):
        if not env.agents:
            env.reset()
        joint = pool[k % len(pool)]
        env.step({a: joint[j] for j, a in enumerate(env.agents)})

    for k in range(CONTROL_HZ):
        step(k)
    steps, start = 0, time.perf_counter()
    while time.perf_counter() - start < seconds:
        step(steps)
        steps += 1
    rate = steps / (time.perf_counter() - start)
    env.close()
    return rate


def pipeline_rate(scenario, arenas, seconds, runs, work):
    """Ticks per second of the same run with hover policies in Python's place."""
    text = scenario.read_text().replace('brain = "external"', 'brain = "hover"')
    text = re.sub(r"(?ms)^\[arena\]\ncount = \d+", f"[arena]\ncount = {arenas}", text)
    ticks = max(1, int(seconds * 4000 / arenas))
    max_s = ticks / CONTROL_HZ
    text = re.sub(r"(?m)^max_s = .*$", f"max_s = {max_s:.3f}", text)
    text = text.replace("[run]\n", f"[run]\nepisodes = {arenas}\nstall_timeout_s = 60.0\n")
    path = Path(work) / f"hover-{scenario.stem}-{arenas}.toml"
    path.write_text(text)
    out = subprocess.run(
        [str(boidspe.find_orchestrator()), "up", str(path), "--runs-dir", str(runs), "--timing"],
        cwd=ROOT, capture_output=True, text=True, check=True,
    )
    run_dir = Path(re.findall(r"(?m)^run: (.*)$", out.stdout)[-1])
    if not run_dir.is_absolute():
        run_dir = ROOT / run_dir
    return json.loads((run_dir / "timing.json").read_text())["ticks_per_s"]


def pybullet_rate(drones, seconds):
    """PyBullet's steps per second of one world of `drones` drones (benches/pybullet)."""
    sys.path.insert(0, str(ROOT / "benches" / "pybullet"))
    try:
        import cf2x_rate
    except ImportError:
        return None
    return cf2x_rate.rate(drones, seconds)


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--quick", action="store_true", help="0.3 s per case instead of 3 s")
    parser.add_argument("--json", type=Path, help="also write the figures to this file")
    args = parser.parse_args()
    seconds = 0.3 if args.quick else 3.0
    rows = []
    with tempfile.TemporaryDirectory() as work:
        runs = Path(work) / "runs"
        for name, arenas, uavs, measure, scenario in [
            ("1v1 vector env", 1, 2, lambda: vector_rate(1, seconds, runs), SLOW_1V1),
            ("1v1 vector env", 16, 2, lambda: vector_rate(16, seconds, runs), SLOW_1V1),
            ("4v1 parallel env", 1, 5, lambda: parallel_rate(seconds, runs), FOUR_V_ONE),
        ]:
            steps = measure()
            alone = pipeline_rate(scenario, arenas, seconds, runs, work)
            bullet = pybullet_rate(uavs, min(seconds, 2.0))
            rows.append(
                {
                    "case": name,
                    "arenas": arenas,
                    "steps_per_s": steps,
                    "env_steps_per_s": steps * arenas,
                    "pipeline_ticks_per_s": alone,
                    "boundary_us": 1e6 / steps - 1e6 / alone,
                    "pybullet_env_steps_per_s": bullet,
                }
            )
    print("| case | arenas | env steps/s | µs/step | hover policy in Python's place: µs/tick | Python's boundary: µs/step | PyBullet env steps/s | this / PyBullet |")
    print("|---|---:|---:|---:|---:|---:|---:|---:|")
    for r in rows:
        bullet = r["pybullet_env_steps_per_s"]
        pybullet = f"{bullet:.0f} | {r['env_steps_per_s'] / bullet:.0f}×" if bullet else "not measured | not measured"
        print(
            f"| {r['case']} | {r['arenas']} | {r['env_steps_per_s']:.0f} | {1e6 / r['steps_per_s']:.1f} | "
            f"{1e6 / r['pipeline_ticks_per_s']:.1f} | {r['boundary_us']:.1f} | {pybullet} |"
        )
    if args.json:
        args.json.write_text(json.dumps(rows))


if __name__ == "__main__":
    main()
