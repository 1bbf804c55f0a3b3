#!/usr/bin/env python3
"""A boids-pe learner in Python, on iceoryx2's Python bindings: it takes the Rust learner's place
(`[learner] command = [...]` in a scenario) and speaks the contract of docs/learner-protocol.md.

Algorithm: advantage-weighted regression (AWR; Peng et al. 2019) of a linear-Gaussian policy.
The policy is linear in a few features of the observation: the evader's position relative to
the pursuer, the pursuer's own position, the evader's velocity, and a bias,
z = Θ·φ(o), μ = tanh(z). It is written into the actor's layout exactly (each feature through a
ReLU pair x = relu(x) − relu(−x), passed on by the second layer, Θ in the output layer), so the
policies run it as any actor. The policies explore around μ; at every meeting the learner takes
the last `HISTORY_TICKS` ticks of transitions, computes the discounted reward-to-go of each
(γ = `learner.gamma`, cut at episode ends, bootstrapped at the history's end), fits a value
baseline V(o) by ridge regression, and refits Θ by least squares of atanh(a) on φ(o) weighted by
exp(A / β), A = return − V(o), β the advantages' spread: the actions that did better than
expected pull the policy toward them. Plain numpy, no autodiff.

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

PROTOCOL_VERSION = "4"
LEARNER_SLOT = 2 + 64  # ProcessSlot::Learner: after every possible policy
HEALTH_READY, HEALTH_IDLE = 1, 2
CONTROL_STOP, CONTROL_START = 1, 2
UAV_FEATURES = 13
# After the UAVs: the capture hold's progress and the episode's time (shared/src/observation.rs).
EPISODE_FEATURES = 2
ACTION_DIM = 4  # the paper's action ([learner] action = "paper")
IDLE_REPORT_S = 0.25
# Transitions the fit looks back over, in ticks of every arena.
HISTORY_TICKS = 960
# Ridge terms of the value and policy fits, and how far Θ moves toward each new fit.
VALUE_RIDGE = 1e-2
POLICY_RIDGE = 1.0
POLICY_STEP = 0.5
# atanh of a clipped action stays finite.
ACTION_CLIP = 0.995


class TransitionHeader(ctypes.Structure):
    _fields_ = [("tick", ctypes.c_uint64), ("agent", ctypes.c_uint32), ("count", ctypes.c_uint32),
                ("obs_dim", ctypes.c_uint32), ("action_dim", ctypes.c_uint32)]

    @staticmethod
    def type_name():
        return "boidspe.TransitionHeader.v2"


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


# Observation indices (docs/learner-protocol.md; 13 per UAV, own UAV first, the evader second):
# the evader's relative position, the pursuer's own position, the evader's velocity. Not the
# pursuer's own velocity: it follows the exploration noise, so a regression of the actions on it
# would learn to repeat the noise ("keep flying the way you fly").
FEATURES = [13, 14, 15, 0, 1, 2]
# Which of φ's entries each output uses: the direction outputs the relative position alone (an
# offset from the arena or a bias would aim beside the evader once close), the speed all of φ.
USES = [[0, 1, 2]] * 3 + [list(range(len(FEATURES) + 1))]


def features(obs):
    """φ(o): the chosen observation entries and a bias."""
    return np.concatenate([obs[..., FEATURES], np.ones(obs.shape[:-1] + (1,), dtype=obs.dtype)], axis=-1)


class LinearPolicy:
    """μ = tanh(Θ·φ(o)), Θ of shape [ACTION_DIM, len(FEATURES) + 1]."""

    def __init__(self):
        self.theta = np.zeros((ACTION_DIM, len(FEATURES) + 1))
        # The speed is |v_m|: around v_m = 0 better speeds on both signs would cancel out, so the
        # speed output starts at tanh(0.42) ≈ 0.4 (the direction outputs start at 0).
        self.theta[3, -1] = 0.42

    def actor_weights(self, obs_dim, hidden):
        """The actor (obs → h1 → h2 → 4, ReLU, ReLU, tanh; weights [in][out] then biases) that
        computes exactly this policy."""
        n = len(FEATURES)
        w1 = np.zeros((obs_dim, hidden[0]))
        b1 = np.zeros(hidden[0])
        for j, index in enumerate(FEATURES):
            w1[index, 2 * j], w1[index, 2 * j + 1] = 1.0, -1.0
        b1[2 * n] = 1.0  # a constant unit for the bias
        w2 = np.zeros((hidden[0], hidden[1]))
        w2[: 2 * n + 1, : 2 * n + 1] = np.eye(2 * n + 1)
        b2 = np.zeros(hidden[1])
        w3 = np.zeros((hidden[1], ACTION_DIM))
        w3[0 : 2 * n : 2] = self.theta[:, :n].T
        w3[1 : 2 * n : 2] = -self.theta[:, :n].T
        b3 = np.zeros(ACTION_DIM)
        w3[2 * n] = self.theta[:, n]
        return np.concatenate([p.ravel() for p in (w1, b1, w2, b2, w3, b3)]).astype(np.float32)

    def fit(self, phi, actions, advantages):
        """One AWR step: Θ moves by the difference between the least-squares fits of atanh(a) on φ
        weighted by exp(A / β) and unweighted. The unweighted fit is what the data says without
        the advantages (the current policy, and whatever the exploration noise left in φ: the
        relative position drifts with the noise that moved the pursuer); only the difference is
        what the advantages add."""
        # A robust scale: the rare crash penalties would otherwise set it and flatten the rest.
        centred = advantages - np.median(advantages)
        beta = 1.4826 * np.median(np.abs(centred)) + 1e-8
        weights = np.exp(np.clip(centred / beta, -3.0, 3.0))
        # The speed is |v_m|: its sign says nothing, and fitted as is, better speeds of both signs
        # would cancel out. The speed output stays positive and learns from |v_m|.
        speed_fixed = np.concatenate([actions[:, :3], np.abs(actions[:, 3:])], axis=1)
        targets = np.arctanh(np.clip(speed_fixed, -ACTION_CLIP, ACTION_CLIP))

        def fit(w, k):
            x = phi[:, USES[k]]
            wx = x * (w / w.mean())[:, None]
            return np.linalg.solve(x.T @ wx + POLICY_RIDGE * np.eye(x.shape[1]), wx.T @ targets[:, k])

        for k in range(ACTION_DIM):
            self.theta[k, USES[k]] += POLICY_STEP * (fit(weights, k) - fit(np.ones_like(weights), k))


def value_features(obs):
    """ψ(o) for the baseline: φ, the squared relative position, and the distance."""
    rel = obs[..., 13:16]
    return np.concatenate([features(obs), rel * rel, np.linalg.norm(rel, axis=-1, keepdims=True)], axis=-1)


def ridge(x, y, strength):
    return np.linalg.solve(x.T @ x + strength * np.eye(x.shape[1]), x.T @ y)


def returns_and_advantages(obs, rewards, terminated, truncated, next_obs, gamma, value):
    """Per arena sequence [ticks, arenas]: the discounted reward-to-go, cut at episode ends
    (bootstrapped with the baseline of the final state where the time limit cut the episode off)
    and bootstrapped with the baseline at the history's end; then the baseline refitted and the
    advantages. Returns (advantages, new value weights)."""
    ticks = rewards.shape[0]
    running = value_features(next_obs[-1]) @ value
    togo = np.zeros_like(rewards)
    for t in range(ticks - 1, -1, -1):
        cut_off = value_features(next_obs[t]) @ value
        going_on = (1.0 - terminated[t]) * (1.0 - truncated[t])
        running = rewards[t] + gamma * (going_on * running + truncated[t] * cut_off)
        togo[t] = running
    psi = value_features(obs).reshape(-1, value.shape[0])
    value = ridge(psi, togo.reshape(-1), VALUE_RIDGE)
    return togo.reshape(-1) - psi @ value, value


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
    obs_dim = UAV_FEATURES * uavs + EPISODE_FEATURES
    hidden = learner["hidden"]
    sync_ticks = learner["sync_ticks"]
    sigma = learner["exploration_sigma"]
    gamma = learner["gamma"]
    if learner["mode"] != "deterministic":
        sys.exit("learner.py speaks the deterministic mode only")
    if learner["action"] != "paper":
        sys.exit('learner.py fits the paper\'s action: the scenario needs [learner] action = "paper"')
    for unit in ("relative_unit_m", "teammate_unit_m"):
        if learner[unit] != 1.0:
            # Its features and step sizes are for the relative position in metres.
            sys.exit(f"learner.py reads relative positions in metres: the scenario needs [learner] {unit} = 1.0")
    if learner["exploration"] == "ou":
        # The Ornstein–Uhlenbeck noise's stationary σ: what the ε of a transition is spread by.
        theta = learner["ou_theta"]
        sigma = sigma / np.sqrt(theta * (2.0 - theta))
    agents = [i for i, t in enumerate(teams) if t.get("learn", False)]
    roles = sorted({0 if teams[i]["role"] == "pursuer" else 1 for i in agents})
    if roles != [0]:
        sys.exit("learner.py trains the pursuers' actor only")
    row = 2 * obs_dim + ACTION_DIM + 3  # o, a, r, o', terminated, truncated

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

    if min(hidden) < 2 * len(FEATURES) + 1:
        sys.exit(f"learner.py needs hidden layers of at least {2 * len(FEATURES) + 1} units, the scenario has {hidden}")
    policy = LinearPolicy()
    value = np.zeros(value_features(np.zeros((1, obs_dim))).shape[1])
    version = 0
    updates = 0

    def publish():
        flat = policy.actor_weights(obs_dim, hidden)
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
    history = deque(maxlen=HISTORY_TICKS)  # per tick: rows of every agent [agents, arenas, row]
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
                flat = policy.actor_weights(obs_dim, hidden)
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
                history.append(np.stack(rows))
                taken += sum(len(r) for r in rows)
            if tick > 0 and tick % sync_ticks == 0:
                if len(history) >= sync_ticks:
                    w = np.stack(history).astype(np.float64)  # [ticks, agents, arenas, row]
                    obs = w[..., :obs_dim]
                    act = w[..., obs_dim:obs_dim + ACTION_DIM]
                    rew = w[..., obs_dim + ACTION_DIM]
                    next_obs = w[..., obs_dim + ACTION_DIM + 1:2 * obs_dim + ACTION_DIM + 1]
                    terminated, truncated = w[..., -2], w[..., -1]
                    ticks = w.shape[0]
                    flat = (ticks, -1)
                    adv, value = returns_and_advantages(obs.reshape(ticks, -1, obs_dim), rew.reshape(flat), terminated.reshape(flat), truncated.reshape(flat),
                                                        next_obs.reshape(ticks, -1, obs_dim), gamma, value)
                    policy.fit(features(obs.reshape(-1, obs_dim)), act.reshape(-1, ACTION_DIM), adv)
                    updates += 1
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
