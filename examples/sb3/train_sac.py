#!/usr/bin/env python3
"""Stable-Baselines3's SAC flies the 1v1 pursuer through boidspe's vector env: the learning
issue's task A (scenarios/python-1v1-slow.toml: no Boids/Apollonius module, an evader in uniform
linear motion at 0.25 m/s, capture 0.2 m held 0.5 s, 10 s episodes), one SB3 env per arena.

Then the deterministic policy is evaluated on seeds training never saw: a run of `--eval-arenas`
arenas with seed `--eval-seed`, each arena's first `--eval-per-arena` episodes (every arena the
same number, so that short episodes are not over-counted). Prints one line of JSON with the
captures, the outcomes, the training's environment steps and wall time.

    .venv/bin/python examples/sb3/train_sac.py [--steps 200000] [--envs 16]
"""

import argparse
import json
import time
from collections import Counter

import numpy as np
import torch
from stable_baselines3 import SAC

import boidspe
from boidspe.sb3 import make_sb3_vec


def evaluate(model, scenario, arenas, per_arena, seed, runs_dir):
    env = boidspe.make_vec(scenario, num_envs=arenas, runs_dir=runs_dir)
    obs, _ = env.reset(seed=seed)
    outcomes = [[] for _ in range(arenas)]
    while min(len(o) for o in outcomes) < per_arena:
        actions, _ = model.predict(obs, deterministic=True)
        obs, _, terminated, truncated, infos = env.step(actions)
        for i in np.flatnonzero(terminated | truncated):
            outcomes[i].append(infos["final_info"]["outcome"][i])
    env.close()
    return Counter(name for arena in outcomes for name in arena[:per_arena])


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--scenario", default="scenarios/python-1v1-slow.toml")
    p.add_argument("--envs", type=int, default=16, help="arenas, one SB3 env each")
    p.add_argument("--steps", type=int, default=200_000, help="environment steps of training, all arenas")
    p.add_argument("--seed", type=int, default=3)
    p.add_argument("--eval-seed", type=int, default=2024)
    p.add_argument("--eval-arenas", type=int, default=20)
    p.add_argument("--eval-per-arena", type=int, default=5)
    p.add_argument("--runs-dir", default="runs")
    p.add_argument("--save", help="write the trained model here (SB3's zip)")
    args = p.parse_args()
    torch.set_num_threads(2)
    env = make_sb3_vec(args.scenario, num_envs=args.envs, runs_dir=args.runs_dir)
    env.seed(args.seed)
    model = SAC(
        "MlpPolicy",
        env,
        # One update per vector step of 16 arenas is SB3's default ratio for a VecEnv; four
        # updates per 16 transitions learn in fewer steps and keep the wall time in bounds.
        train_freq=1,
        gradient_steps=4,
        batch_size=256,
        learning_starts=5_000,
        # 48 decisions a second: a 0.5 s hold is 24 ticks, γ = 0.99 a horizon of 2 s.
        gamma=0.99,
        # The built-in learners' default size: an update takes a fraction of 256 × 256's.
        policy_kwargs={"net_arch": [64, 64]},
        seed=args.seed,
        verbose=0,
    )
    began = time.perf_counter()
    model.learn(total_timesteps=args.steps)
    train_s = time.perf_counter() - began
    env.close()
    if args.save:
        model.save(args.save)
    outcomes = evaluate(model, args.scenario, args.eval_arenas, args.eval_per_arena, args.eval_seed, args.runs_dir)
    episodes = args.eval_arenas * args.eval_per_arena
    print(json.dumps({
        "algorithm": "SB3 SAC",
        "scenario": args.scenario,
        "train_steps": args.steps,
        "train_envs": args.envs,
        "train_wall_s": round(train_s, 1),
        "eval_seed": args.eval_seed,
        "eval_episodes": episodes,
        "captures": outcomes.get("capture", 0),
        "outcomes": dict(outcomes),
    }))


if __name__ == "__main__":
    main()
