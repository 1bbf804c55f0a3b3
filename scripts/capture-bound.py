#!/usr/bin/env python3
"""How many of an evaluation's episodes any pursuer could capture: an upper bound.

    scripts/capture-bound.py SCENARIO [--trials N] [--episodes M]

SCENARIO is a 1v1 scenario whose evader does not react to the pursuer (`brain = "linear"`,
`"random"`, whose seeded headings depend on its own position alone, or `"hover"`), so that its
path is the same whatever the pursuer does (but for the pursuer's wake and contact). The script
evaluates it as `orchestrator eval` does, on the same seeds, with the pursuer hovering where it
spawned and a capture radius too small to end an episode, recorded, so that every evader path is
known up to the time limit or the evader's own crash. Then for each episode it asks whether a
pursuer that flies straight at its maximum speed from its first tick (no acceleration, no drag,
no wake) could come within the scenario's capture radius of that path and stay there for `hold_s`
before the time limit, or before the evader crashes: a pursuer at least as fast as the evader can
hold once it is there, so the earliest such meeting plus the hold decides. Prints one line: the episodes and how many the bound allows.

With --straight-to-target the evader is not the scenario's: from where it spawned it flies straight
at its maximum speed to the nearest point of the scenario's `[episode] evader_target` (the
self-play evader's safe area), and its arrival ends the episode uncaptured, as an evader that does
the obvious thing would (the bound on the paper's Table 5 against such an evader).
"""

import argparse
import csv
import math
import re
import subprocess
import sys
import tempfile
import tomllib
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent


def hovering_copy(text: str) -> str:
    """SCENARIO's text with its pursuer hovering, no module, no capture, recorded."""
    blocks = text.split("[[team]]")
    for i, block in enumerate(blocks[1:], 1):
        if re.search(r'^role = "pursuer"', block, re.M):
            block = re.sub(r'^(brain|weights|learn|command) = .*\n', "", block, flags=re.M)
            blocks[i] = block.replace('role = "pursuer"\n', 'role = "pursuer"\nbrain = "hover"\n', 1)
    text = "[[team]]".join(blocks)
    for key, value in (("capture_radius", "0.001"), ("record", "true"), ("apollonius_weight", "0.0")):
        text, n = re.subn(rf"^{key} = .*$", f"{key} = {value}", text, flags=re.M)
        if n != 1 and key != "apollonius_weight":
            sys.exit(f"the scenario must set {key} once (it sets it {n} times)")
    return text


def straight_flight(start: np.ndarray, target: dict, speed: float, times: np.ndarray) -> tuple[np.ndarray, float]:
    """An evader's straight flight at `speed` from `start` to the ball `target`: its path at `times`
    (it stops at the ball) and when it arrives."""
    centre = np.array(target["center"], dtype=float)
    gap = np.linalg.norm(centre - start) - target["radius"]
    if gap <= 0.0:
        return np.repeat(start[None, :], len(times), axis=0), 0.0
    heading = (centre - start) / np.linalg.norm(centre - start)
    travelled = np.minimum(times * speed, gap)
    return start + travelled[:, None] * heading, gap / speed


def bound_of_trial(
    trial: Path, pursuer_speed: float, radius: float, hold: float, limit: float, to_target: tuple[dict, float] | None
) -> tuple[int, int]:
    scenario = tomllib.loads((trial / "scenario.toml").read_text())
    roles = [t["role"] for t in scenario["team"]]
    pursuer_uav, evader_uav = roles.index("pursuer"), roles.index("evader")
    dt = 1.0 / scenario["physics"]["control_hz"]
    paths: dict[tuple[int, int, int], list[list[float]]] = {}
    with (trial / "trajectory.csv").open() as f:
        for row in csv.DictReader(f):
            key = (int(row["arena"]), int(row["episode"]), int(row["uav"]))
            paths.setdefault(key, []).append([float(row[k]) for k in ("x", "y", "z", "vx", "vy", "vz")])
    ticks = int(round(limit / dt))
    times = np.arange(ticks) * dt
    episodes = allowed = 0
    with (trial / "episodes.csv").open() as f:
        for row in csv.DictReader(f):
            arena, number = int(row["arena"]), int(row["episode"])
            start = np.array(paths[(arena, number, pursuer_uav)][0][:3])
            evader = np.array(paths[(arena, number, evader_uav)])
            if to_target is not None:
                target, evader_speed = to_target
                path, arrival = straight_flight(evader[0, :3], target, evader_speed, times)
                end = min(limit, arrival)
            else:
                evader_crashed = row["outcome"] == "crash" and str(evader_uav) in row["touched_faces"].split(";")
                end = float(row["duration_s"]) if evader_crashed else limit
                # Past its recording (an episode that ended early otherwise), the evader flies on straight.
                path = np.empty((ticks, 3))
                known = min(len(evader), ticks)
                path[:known] = evader[:known, :3]
                path[known:] = evader[known - 1, :3] + evader[known - 1, 3:] * (np.arange(1, ticks - known + 1)[:, None] * dt)
            reach = np.linalg.norm(path - start, axis=1) <= radius + pursuer_speed * times
            meet = times[reach][0] if reach.any() else math.inf
            episodes += 1
            allowed += meet + hold <= end + 1e-9
    return episodes, allowed


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("scenario", type=Path)
    parser.add_argument("--trials", type=int, default=5)
    parser.add_argument("--episodes", type=int, default=20)
    parser.add_argument("--straight-to-target", action="store_true",
                        help="the evader flies straight to [episode] evader_target at its maximum speed")
    args = parser.parse_args()
    text = args.scenario.read_text()
    scenario = tomllib.loads(text)
    teams = scenario["team"]
    roles = [t["role"] for t in teams]
    if sorted(roles) != ["evader", "pursuer"] or any(t.get("count", 1) != 1 for t in teams):
        sys.exit(f"{args.scenario}: the bound is for one pursuer and one evader")
    evader = teams[roles.index("evader")]
    if evader.get("brain", "hover") not in ("linear", "random", "hover"):
        sys.exit(f"{args.scenario}: the evader's brain is {evader['brain']!r}; the bound needs one that does not react")
    pursuer_speed = teams[roles.index("pursuer")]["max_speed"]
    episode = scenario["episode"]
    radius, hold, limit = episode["capture_radius"], episode.get("hold_s", 0.0), episode["max_s"]
    to_target = None
    if args.straight_to_target:
        if "evader_target" not in episode:
            sys.exit(f"{args.scenario}: --straight-to-target needs [episode] evader_target")
        to_target = (episode["evader_target"], evader["max_speed"])
    with tempfile.TemporaryDirectory() as scratch:
        copy = Path(scratch) / args.scenario.name
        copy.write_text(hovering_copy(text))
        run = subprocess.run(
            [str(ROOT / "target/release/orchestrator"), "eval", str(copy), "--trials", str(args.trials),
             "--episodes", str(args.episodes), "--runs-dir", scratch],
            capture_output=True, text=True)
        if run.returncode != 0:
            sys.exit(f"orchestrator eval failed ({run.returncode}):\n{run.stderr}")
        eval_dir = Path(re.findall(r"^run: (.*)$", run.stdout, re.M)[-1])
        totals = np.zeros(2, dtype=int)
        for trial in sorted(eval_dir.glob("trial-*")):
            totals += bound_of_trial(trial, pursuer_speed, radius, hold, limit, to_target)
    episodes, allowed = totals
    against = " of an evader flying straight to its target" if args.straight_to_target else ""
    print(f"{args.scenario}: {episodes} episodes, {allowed} within reach of a straight flight at full speed{against}")


if __name__ == "__main__":
    main()
