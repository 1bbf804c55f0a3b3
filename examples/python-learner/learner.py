#!/usr/bin/env python3
"""A boids-pe learner in Python, on iceoryx2's Python bindings: it takes the Rust learner's place
(`[learner] command = [...]` in a scenario) and speaks the contract of docs/learner-protocol.md.

Algorithm: REINFORCE with a truncated, discounted reward-to-go. The policies explore with
noise around the actor's output μ(o) (Gaussian, or Ornstein–Uhlenbeck, whose direction persists
over ticks so that its effect on the flight shows), so the noise ε = a − μ(o) of every transition
is known here; at every meeting the actor moves along
Σ A·ε/σ² · ∂μ/∂θ, A the reward-to-go over the window (γ = `learner.gamma`, cut at episode ends
and at the window's end) minus its mean, over its standard deviation. Plain numpy, no autodiff.

Usage (the orchestrator passes these): learner.py --run-id ID --scenario FILE --run-dir DIR
"""

import argparse
import ctypes
import struct
import sys
import time
import tomllib
from collections import deque
from pathlib import Path

import iceoryx2 as iox2
import numpy as np

PROTOCOL_VERSION = "2"
LEARNER_SLOT = 2 + 64  # ProcessSlot::Learner: after every possible policy
HEALTH_READY, HEALTH_IDLE = 1, 2
CONTROL_STOP, CONTROL_START = 1, 2
UAV_FEATURES = 13
ACTION_DIM = 4
IDLE_REPORT_S = 0.25
LEARNING_RATE = 0.3
MAX_STEP_NORM = 1.0


class TransitionHeader(ctypes.Structure):
    _fields_ = [("tick", ctypes.c_uint64), ("agent", ctypes.c_uint32), ("count", ctypes.c_uint32),
                ("obs_dim", ctypes.c_uint32), ("action_dim", ctypes.c_uint32)]

    @staticmethod
    def type_name():
        return "boidspe.TransitionHeader.v1"


class WeightsHeader(ctypes.Structure):
    _fields_ = [("version", ctypes.c_uint64), ("layout_hash", ctypes.c_uint64), ("updates", ctypes.c_uint64),
                ("obs_dim", ctypes.c_uint32), ("hidden", ctypes.c_uint32 * 2), ("action_dim", ctypes.c_uint32),
                ("role", ctypes.c_uint32), ("reserved", ctypes.c_uint32)]

    @staticmethod
    def type_name():
        return "boidspe.WeightsHeader.v1"


class Health(ctypes.Structure):
    _fields_ = [("process", ctypes.c_uint32), ("kind", ctypes.c_uint32), ("tick", ctypes.c_uint64)]

    @staticmethod
    def type_name():
        return "boidspe.Health.v1"


class Control(ctypes.Structure):
    _fields_ = [("command", ctypes.c_uint32)]

    @staticmethod
    def type_name():
        return "boidspe.Control.v1"


def fnv1a(data: bytes) -> int:
    h = 0xCBF29CE484222325
    for b in data:
        h = ((h ^ b) * 0x100000001B3) & 0xFFFFFFFFFFFFFFFF
    return h


def layout_hash(obs_dim, hidden):
    text = f"boidspe.actor.v1 mlp obs={obs_dim} relu{hidden[0]} relu{hidden[1]} tanh{ACTION_DIM} W[in][out]+b f32"
    return fnv1a(text.encode())


class Actor:
    """obs → h1 → h2 → 4 (ReLU, ReLU, tanh); weights as [in][out] then biases, as the policy reads them."""

    def __init__(self, obs_dim, hidden, rng):
        dims = [obs_dim, hidden[0], hidden[1], ACTION_DIM]
        self.params = []
        for i, (fan_in, fan_out) in enumerate(zip(dims, dims[1:])):
            bound = 3e-3 if i == 2 else 1.0 / np.sqrt(fan_in)
            self.params.append(rng.uniform(-bound, bound, (fan_in, fan_out)).astype(np.float32))
            self.params.append(rng.uniform(-bound, bound, fan_out).astype(np.float32))
        # The speed is |v_m|: around v_m = 0 a Gaussian policy's gradient for it cancels out, so
        # the speed output starts at tanh(0.42) ≈ 0.4 (the direction outputs start near 0).
        self.params[-1][3] = 0.42

    def flat(self):
        return np.concatenate([p.ravel() for p in self.params]).astype(np.float32)

    def forward(self, obs):
        w1, b1, w2, b2, w3, b3 = self.params
        h1 = np.maximum(obs @ w1 + b1, 0.0)
        h2 = np.maximum(h1 @ w2 + b2, 0.0)
        return h1, h2, np.tanh(h2 @ w3 + b3)

    def reinforce(self, obs, actions, advantages, sigma):
        """One step along Σ A·ε/σ² · ∂μ/∂θ, its norm capped."""
        w1, b1, w2, b2, w3, b3 = self.params
        h1, h2, mu = self.forward(obs)
        g = advantages[:, None] * (actions - mu) / (sigma * sigma) / len(obs)
        dz3 = g * (1.0 - mu * mu)
        dh2 = (dz3 @ w3.T) * (h2 > 0)
        dh1 = (dh2 @ w2.T) * (h1 > 0)
        grads = [obs.T @ dh1, dh1.sum(0), h1.T @ dh2, dh2.sum(0), h2.T @ dz3, dz3.sum(0)]
        norm = np.sqrt(sum(float((gr * gr).sum()) for gr in grads))
        scale = LEARNING_RATE * min(1.0, MAX_STEP_NORM / max(norm, 1e-12))
        self.params = [p + (scale * gr).astype(np.float32) for p, gr in zip(self.params, grads)]


def reward_to_go(rewards, dones, gamma):
    """Per arena sequence [ticks, arenas]: discounted sums, cut at episode ends and the window's end."""
    out = np.zeros_like(rewards)
    running = np.zeros(rewards.shape[1], dtype=np.float64)
    for t in range(rewards.shape[0] - 1, -1, -1):
        running = rewards[t] + gamma * running * (1.0 - dones[t])
        out[t] = running
    return out


def main():
    args = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    args.add_argument("--run-id", required=True)
    args.add_argument("--scenario", required=True, type=Path)
    args.add_argument("--run-dir", required=True, type=Path)
    a = args.parse_args()

    text = a.scenario.read_bytes()
    s = tomllib.loads(text.decode())
    learner = s["learner"]
    teams = [t for t in s["team"] for _ in range(t["count"])]
    uavs = len(teams)
    arenas = s["arena"]["count"]
    obs_dim = UAV_FEATURES * uavs
    hidden = learner["hidden"]
    sync_ticks = learner["sync_ticks"]
    sigma = learner["exploration_sigma"]
    gamma = learner["gamma"]
    if learner["mode"] != "deterministic":
        sys.exit("learner.py speaks the deterministic mode only")
    if learner["exploration"] == "ou":
        # The Ornstein–Uhlenbeck noise's stationary σ: what the ε of a transition is spread by.
        theta = learner["ou_theta"]
        sigma = sigma / np.sqrt(theta * (2.0 - theta))
    agents = [i for i, t in enumerate(teams) if t.get("learn", False)]
    roles = sorted({0 if teams[i]["role"] == "pursuer" else 1 for i in agents})
    if roles != [0]:
        sys.exit("learner.py trains the pursuers' actor only")
    row = 2 * obs_dim + ACTION_DIM + 2

    config = iox2.config.default()
    config.global_cfg.prefix = iox2.FileName.new(f"bpe_{fnv1a(a.run_id.encode()):016x}_")
    node = iox2.NodeBuilder.new().config(config).name(iox2.NodeName.new("learner")).create(iox2.ServiceType.Ipc)
    verifier = (iox2.AttributeVerifier.new()
                .require(iox2.AttributeKey.new("boidspe.protocol"), iox2.AttributeValue.new(PROTOCOL_VERSION))
                .require(iox2.AttributeKey.new("boidspe.scenario"), iox2.AttributeValue.new(f"{fnv1a(text):016x}")))

    def pubsub(name, payload, header=None):
        builder = node.service_builder(iox2.ServiceName.new(name)).publish_subscribe(payload)
        if header is not None:
            builder = builder.user_header(header)
        return builder.open_with_attributes(verifier)

    def event(name):
        return node.service_builder(iox2.ServiceName.new(name)).event().open_with_attributes(verifier)

    transitions = []
    for agent in agents:
        name = f"boidspe/transition/{agent}"
        transitions.append((pubsub(name, iox2.Slice[ctypes.c_float], TransitionHeader).subscriber_builder().create(),
                            event(name).listener_builder().create()))
    weights_name = "boidspe/weights/0"
    weights_out = pubsub(weights_name, iox2.Slice[ctypes.c_float], WeightsHeader).publisher_builder() \
        .initial_max_slice_len(obs_dim * hidden[0] + hidden[0] + hidden[0] * hidden[1] + hidden[1] + hidden[1] * ACTION_DIM + ACTION_DIM) \
        .create()
    weights_notify = event(weights_name).notifier_builder().create()
    control_in = pubsub("boidspe/control", Control).subscriber_builder().create()
    health_name = f"boidspe/health/{LEARNER_SLOT}"
    health_out = pubsub(health_name, Health).publisher_builder().create()
    health_notify = event(health_name).notifier_builder().create()

    def report(kind, tick):
        health_out.send_copy(Health(LEARNER_SLOT, kind, tick))
        health_notify.notify()

    actor = Actor(obs_dim, hidden, np.random.default_rng(s["seed"]))
    version = 0
    updates = 0

    def publish():
        flat = actor.flat()
        sample = weights_out.loan_slice_uninit(len(flat))
        h = sample.user_header().contents
        h.version, h.layout_hash, h.updates, h.obs_dim = version, layout_hash(obs_dim, hidden), updates, obs_dim
        h.hidden[0], h.hidden[1] = hidden
        h.action_dim, h.role, h.reserved = ACTION_DIM, 0, 0
        ctypes.memmove(sample.payload().as_ptr(), flat.ctypes.data, flat.nbytes)
        sample.assume_init().send()
        weights_notify.notify()

    log = open(a.run_dir / "learning.csv", "w")
    log.write("role,version,updates,transitions,critic_loss,actor_loss\n")
    staged = [deque() for _ in agents]  # per agent: (tick, rows [count, row])
    window = []  # rows since the last meeting, per tick: (rows of every agent)
    taken = 0
    report(HEALTH_READY, 0)
    last_report = last_busy = time.monotonic()
    while True:
        busy = False
        while (control := control_in.receive()) is not None:
            command = control.payload().contents.command
            if command == CONTROL_START:
                publish()
                log.write(f"pursuer,{version},{updates},{taken},,\n")
            elif command == CONTROL_STOP:
                flat = actor.flat()
                header = b"BPEACTR1" + struct.pack("<QIIIIQ", layout_hash(obs_dim, hidden), obs_dim, hidden[0], hidden[1], ACTION_DIM, len(flat))
                (a.run_dir / "pursuer.weights").write_bytes(header + flat.astype("<f4").tobytes())
                log.close()
                return 0
        for (subscriber, _), queue in zip(transitions, staged):
            while (sample := subscriber.receive()) is not None:
                h = sample.user_header().contents
                n = h.count * row
                values = np.ctypeslib.as_array((ctypes.c_float * n).from_address(sample.payload().as_ptr())).copy()
                queue.append((h.tick, values.reshape(h.count, row)))
                busy = True
        # Deterministic meetings: tick by tick, once every agent has delivered it.
        while all(staged):
            tick = 0
            rows = []
            for queue in staged:
                tick, r = queue.popleft()
                rows.append(r)
            if all(len(r) == arenas for r in rows):
                window.append(np.stack(rows))  # [agents, arenas, row]
                taken += sum(len(r) for r in rows)
            if tick > 0 and tick % sync_ticks == 0:
                if window:
                    w = np.stack(window)  # [ticks, agents, arenas, row]
                    obs = w[..., :obs_dim]
                    act = w[..., obs_dim:obs_dim + ACTION_DIM]
                    rew = w[..., obs_dim + ACTION_DIM].astype(np.float64)
                    done = w[..., -1].astype(np.float64)
                    ticks = w.shape[0]
                    togo = reward_to_go(rew.reshape(ticks, -1), done.reshape(ticks, -1), gamma).reshape(rew.shape)
                    adv = (togo - togo.mean()) / (togo.std() + 1e-6)
                    actor.reinforce(obs.reshape(-1, obs_dim), act.reshape(-1, ACTION_DIM), adv.reshape(-1).astype(np.float32), sigma)
                    updates += 1
                    window = []
                version = tick // sync_ticks
                publish()
                log.write(f"pursuer,{version},{updates},{taken},,\n")
            busy = True
        now = time.monotonic()
        if busy:
            last_busy = now
        elif now - last_busy >= IDLE_REPORT_S and now - last_report >= IDLE_REPORT_S:
            # Waiting a whole interval for input: not the one holding the tick.
            report(HEALTH_IDLE, version)
            last_report = now
        if not busy:
            time.sleep(0.0002)


if __name__ == "__main__":
    sys.exit(main())
