#!/usr/bin/env python3
"""Soft Actor-Critic in one file, in CleanRL's manner (every detail in sight, no framework), over
boidspe's Gymnasium vector env: the pursuer of scenarios/python-1v1-slow.toml (the learning
issue's task A), one sub-env per arena.

What the vector env gives a learner, used as Gymnasium means it: the next episode's first
observation comes on the step that ended one (same-step autoreset), so the transition's o' is
`infos["final_obs"][i]` there; a timeout is `truncated` and is bootstrapped from, a capture or a
crash `terminated` and is not. Prints the training capture rate as it goes, then evaluates the
deterministic policy on seeds training never saw (as examples/sb3/train_sac.py does) and prints
one line of JSON. Needs torch (`./scripts/setup.sh --sb3`).

    .venv/bin/python examples/cleanrl_sac.py [--total-steps 200000] [--num-envs 16]
"""

import argparse
import json
import time

import numpy as np
import torch
import torch.nn as nn
import torch.nn.functional as F

import boidspe

LOG_STD_MIN, LOG_STD_MAX = -5.0, 2.0


def mlp(inputs, outputs, hidden):
    return nn.Sequential(nn.Linear(inputs, hidden), nn.ReLU(), nn.Linear(hidden, hidden), nn.ReLU(), nn.Linear(hidden, outputs))


class Actor(nn.Module):
    """A tanh-squashed Gaussian; the action space is [-1, 1]ⁿ, so no rescaling."""

    def __init__(self, obs_dim, act_dim, hidden):
        super().__init__()
        self.body = mlp(obs_dim, 2 * act_dim, hidden)

    def forward(self, obs):
        mean, log_std = self.body(obs).chunk(2, dim=-1)
        log_std = LOG_STD_MIN + 0.5 * (LOG_STD_MAX - LOG_STD_MIN) * (torch.tanh(log_std) + 1)
        return mean, log_std

    def sample(self, obs):
        mean, log_std = self(obs)
        normal = torch.distributions.Normal(mean, log_std.exp())
        u = normal.rsample()
        action = torch.tanh(u)
        log_prob = (normal.log_prob(u) - torch.log(1 - action.pow(2) + 1e-6)).sum(-1)
        return action, log_prob, torch.tanh(mean)


class Replay:
    def __init__(self, size, obs_dim, act_dim):
        self.o = np.zeros((size, obs_dim), np.float32)
        self.a = np.zeros((size, act_dim), np.float32)
        self.r = np.zeros(size, np.float32)
        self.o2 = np.zeros((size, obs_dim), np.float32)
        self.d = np.zeros(size, np.float32)
        self.size, self.n, self.i = size, 0, 0

    def add(self, o, a, r, o2, d):
        for k in range(len(o)):
            self.o[self.i], self.a[self.i], self.r[self.i], self.o2[self.i], self.d[self.i] = o[k], a[k], r[k], o2[k], d[k]
            self.i = (self.i + 1) % self.size
            self.n = min(self.n + 1, self.size)

    def sample(self, rng, batch):
        j = rng.integers(0, self.n, batch)
        return [torch.as_tensor(x[j]) for x in (self.o, self.a, self.r, self.o2, self.d)]


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--scenario", default="scenarios/python-1v1-slow.toml")
    p.add_argument("--num-envs", type=int, default=16)
    p.add_argument("--total-steps", type=int, default=200_000, help="environment steps, all arenas")
    p.add_argument("--learning-starts", type=int, default=5_000)
    p.add_argument("--updates-per-step", type=int, default=4, help="updates per vector step")
    p.add_argument("--batch", type=int, default=256)
    p.add_argument("--gamma", type=float, default=0.99)
    p.add_argument("--tau", type=float, default=0.005)
    p.add_argument("--lr", type=float, default=3e-4)
    p.add_argument("--hidden", type=int, default=64)
    p.add_argument("--seed", type=int, default=3)
    p.add_argument("--eval-seed", type=int, default=2024)
    p.add_argument("--eval-arenas", type=int, default=20, help="evaluation: each arena's first --eval-per-arena episodes")
    p.add_argument("--eval-per-arena", type=int, default=5)
    p.add_argument("--runs-dir", default="runs")
    args = p.parse_args()
    torch.manual_seed(args.seed)
    torch.set_num_threads(2)
    rng = np.random.default_rng(args.seed)

    env = boidspe.make_vec(args.scenario, num_envs=args.num_envs, runs_dir=args.runs_dir)
    obs_dim, act_dim = env.single_observation_space.shape[0], env.single_action_space.shape[0]
    actor = Actor(obs_dim, act_dim, args.hidden)
    q1, q2 = mlp(obs_dim + act_dim, 1, args.hidden), mlp(obs_dim + act_dim, 1, args.hidden)
    q1_target, q2_target = mlp(obs_dim + act_dim, 1, args.hidden), mlp(obs_dim + act_dim, 1, args.hidden)
    q1_target.load_state_dict(q1.state_dict())
    q2_target.load_state_dict(q2.state_dict())
    q_optimizer = torch.optim.Adam([*q1.parameters(), *q2.parameters()], lr=args.lr)
    actor_optimizer = torch.optim.Adam(actor.parameters(), lr=args.lr)
    target_entropy = -float(act_dim)
    log_alpha = torch.zeros(1, requires_grad=True)
    alpha_optimizer = torch.optim.Adam([log_alpha], lr=args.lr)
    replay = Replay(1_000_000, obs_dim, act_dim)

    obs, _ = env.reset(seed=args.seed)
    began, steps, outcomes = time.perf_counter(), 0, []
    while steps < args.total_steps:
        if steps < args.learning_starts:
            actions = env.action_space.sample()
        else:
            with torch.no_grad():
                actions = actor.sample(torch.as_tensor(obs))[0].numpy()
        next_obs, rewards, terminated, truncated, infos = env.step(actions)
        target_obs = next_obs.copy()
        for i in np.flatnonzero(terminated | truncated):
            target_obs[i] = infos["final_obs"][i]
            outcomes.append(infos["final_info"]["outcome"][i])
        replay.add(obs, actions, rewards, target_obs, terminated.astype(np.float32))
        obs = next_obs
        steps += args.num_envs
        if steps < args.learning_starts:
            continue
        for _ in range(args.updates_per_step):
            o, a, r, o2, d = replay.sample(rng, args.batch)
            alpha = log_alpha.exp().detach()
            with torch.no_grad():
                a2, logp2, _ = actor.sample(o2)
                x2 = torch.cat([o2, a2], -1)
                q_next = torch.min(q1_target(x2), q2_target(x2)).squeeze(-1) - alpha * logp2
                target = r + args.gamma * (1 - d) * q_next
            x = torch.cat([o, a], -1)
            q_loss = F.mse_loss(q1(x).squeeze(-1), target) + F.mse_loss(q2(x).squeeze(-1), target)
            q_optimizer.zero_grad()
            q_loss.backward()
            q_optimizer.step()
            new_a, logp, _ = actor.sample(o)
            xa = torch.cat([o, new_a], -1)
            actor_loss = (alpha * logp - torch.min(q1(xa), q2(xa)).squeeze(-1)).mean()
            actor_optimizer.zero_grad()
            actor_loss.backward()
            actor_optimizer.step()
            alpha_loss = -(log_alpha * (logp.detach() + target_entropy)).mean()
            alpha_optimizer.zero_grad()
            alpha_loss.backward()
            alpha_optimizer.step()
            with torch.no_grad():
                for net, target_net in ((q1, q1_target), (q2, q2_target)):
                    for w, w_target in zip(net.parameters(), target_net.parameters()):
                        w_target.mul_(1 - args.tau).add_(args.tau * w)
        if len(outcomes) >= 20 and steps % (args.num_envs * 480) < args.num_envs:
            last = outcomes[-20:]
            print(f"{steps} steps, {time.perf_counter() - began:.0f} s: capture rate of the last 20 episodes {last.count('capture') / 20:.2f}", flush=True)
    env.close()
    train_s = time.perf_counter() - began

    # The deterministic policy (the squashed mean) on seeds training never saw.
    env = boidspe.make_vec(args.scenario, num_envs=args.eval_arenas, runs_dir=args.runs_dir)
    obs, _ = env.reset(seed=args.eval_seed)
    ended = [[] for _ in range(args.eval_arenas)]
    while min(len(e) for e in ended) < args.eval_per_arena:
        with torch.no_grad():
            actions = actor.sample(torch.as_tensor(obs))[2].numpy()
        obs, _, terminated, truncated, infos = env.step(actions)
        for i in np.flatnonzero(terminated | truncated):
            ended[i].append(infos["final_info"]["outcome"][i])
    env.close()
    evaluated = [name for arena in ended for name in arena[: args.eval_per_arena]]
    print(json.dumps({
        "algorithm": "CleanRL-style SAC",
        "train_steps": steps,
        "train_wall_s": round(train_s, 1),
        "train_episodes": len(outcomes),
        "train_captures_last_100": outcomes[-100:].count("capture"),
        "eval_seed": args.eval_seed,
        "eval_episodes": len(evaluated),
        "captures": evaluated.count("capture"),
        "outcomes": {name: evaluated.count(name) for name in sorted(set(evaluated))},
    }))


if __name__ == "__main__":
    main()
