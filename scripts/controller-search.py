#!/usr/bin/env python3
"""Search the `[controller]` values of a floor-herding Boids + Apollonius scenario for captures.

    scripts/controller-search.py [--random N] [--climb N] [--rng SEED]
                                 [--select 13,7] [--check 14,8,3,21] [--out report.md] [scenario.toml]

Every candidate is the scenario with some `[controller]` values replaced, counted by
`orchestrator eval` (5 trials x 20 episodes, deterministic). First `--random` candidates drawn
uniformly from RANGES, each counted from the first `--select` seed; then `--climb` steps from
the best of them (with `--random 0`, from the scenario's own values, to refine them), each
changing one to three values by a Gaussian step (15% of its range) and kept if it captures
more over all the `--select` seeds. Last, the scenario as written and the best candidate are
counted from every `--select` and `--check` seed: the check seeds took no part in the search,
so their rows say whether the gain is more than the choice of seeds.
Writes docs/results/controller-search-<name>.md (or --out). Standard library only; two evals at
a time.
"""
import argparse
import concurrent.futures
import json
import os
import random
import re
import shutil
import subprocess
import sys
import tempfile

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
ORCHESTRATOR = os.path.join(ROOT, "target", "release", "orchestrator")

# The values the floor layout reads (services/controller/src/encircle/floor.rs), each over a range around the
# values that capture at all in docs/results/controller-sweep-4v1-fast-evader-boids.md.
RANGES = {
    "ring_radius": (0.7, 1.9),
    "ring_height": (0.05, 0.7),
    "corner_inset": (0.6, 1.45),
    "intercept_distance": (0.2, 1.2),
    "escape_distance": (1.3, 3.5),
    "approach_radius": (0.2, 0.5),
    "strike_coverage": (0.5, 0.97),
    "strike_distance": (0.09, 0.19),
    "k1_separation": (0.0, 2.0),
    "evader_lag_s": (0.03, 0.3),
}


def variant(text, values, seed):
    """The scenario's text with its top-level seed and the given [controller] values replaced."""
    text = re.sub(r"^seed = .*$", f"seed = {seed}", text, count=1, flags=re.M)
    kept = [line for line in text.splitlines() if line.split(" =")[0] not in values]
    lines = "".join(f"{k} = {v}\n" for k, v in values.items())
    return "\n".join(kept).replace("[controller]\n", "[controller]\n" + lines, 1) + "\n"


def written_values(text):
    """The scenario's own values of RANGES' keys, from its [controller] section."""
    section = text.split("[controller]\n", 1)[1].split("\n[", 1)[0]
    found = (re.search(rf"^{k} = ([0-9.eE+-]+)\s*$", section, re.M) for k in RANGES)
    return {k: float(m.group(1)) for k, m in zip(RANGES, found) if m}


class Counter:
    """Counts the captures of one scenario's variants; two evals at a time."""

    def __init__(self, scenario, work):
        self.text = open(scenario).read()
        self.work = work
        self.written = written_values(self.text)
        # The evaluations are deterministic: each (values, seed) is run once, then remembered.
        self.counted = {}
        if not re.search(r"^seed = ", self.text, re.M) or "[controller]\n" not in self.text:
            sys.exit(f"{scenario}: needs a top-level `seed = ` line and a [controller] section")

    def one(self, values, seed):
        # Keyed by every value the variant has, so that the scenario's own values given
        # explicitly are the scenario as written.
        key = (json.dumps({**self.written, **values}, sort_keys=True), seed)
        if key not in self.counted:
            self.counted[key] = self.evaluate(values, seed)
        return self.counted[key]

    def evaluate(self, values, seed):
        folder = tempfile.mkdtemp(dir=self.work)
        path = os.path.join(folder, "scenario.toml")
        with open(path, "w") as f:
            f.write(variant(self.text, values, seed))
        done = subprocess.run([ORCHESTRATOR, "eval", path, "--runs-dir", folder], capture_output=True, text=True)
        if done.returncode != 0:
            sys.exit(f"orchestrator eval of {json.dumps(values)} from seed {seed} failed:\n{done.stderr}")
        run = [line[5:] for line in done.stdout.splitlines() if line.startswith("run: ")][-1]
        with open(os.path.join(run, "eval.csv")) as f:
            captures = sum(int(row.split(",")[2]) for row in f.read().splitlines()[1:])
        shutil.rmtree(folder)
        return captures

    def per_seed(self, values, seeds):
        with concurrent.futures.ThreadPoolExecutor(2) as pool:
            return list(pool.map(lambda s: self.one(values, s), seeds))


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("scenario", nargs="?", default="scenarios/4v1-fast-evader-boids.toml")
    parser.add_argument("--random", type=int, default=100)
    parser.add_argument("--climb", type=int, default=45)
    parser.add_argument("--rng", type=int, default=2)
    parser.add_argument("--select", default="13,7")
    parser.add_argument("--check", default="14,8,3,21")
    parser.add_argument("--out", help="the report's path (default docs/results/controller-search-<name>.md)")
    args = parser.parse_args()
    if args.random < 0:
        parser.error("--random must be 0 (climb from the scenario's values) or more")
    os.chdir(ROOT)
    try:
        select = [int(s) for s in args.select.split(",")]
        check = [int(s) for s in args.check.split(",")]
    except ValueError:
        parser.error(f"--select {args.select!r} and --check {args.check!r} must be comma-separated integer seeds")
    if not os.path.isfile(args.scenario):
        parser.error(f"{args.scenario}: no such scenario file")
    text = open(args.scenario).read()
    if not re.search(r'^herding = "floor"', text, re.M):
        parser.error(f"{args.scenario}: RANGES are the floor layout's values; set herding = \"floor\"")
    if args.random == 0 and "[controller]\n" in text:
        missing = sorted(set(RANGES) - set(written_values(text)))
        if missing:
            parser.error(f"{args.scenario}: --random 0 climbs from the scenario's own values, but its [controller] section does not set {', '.join(missing)}")
    subprocess.run(["cargo", "build", "--release", "--workspace", "--bins"], check=True)
    rng = random.Random(args.rng)
    work = tempfile.mkdtemp(prefix="boidspe-search-")
    try:
        counter = Counter(args.scenario, work)
        draws = [{k: round(rng.uniform(lo, hi), 3) for k, (lo, hi) in RANGES.items()} for _ in range(args.random)]
        if draws:
            with concurrent.futures.ThreadPoolExecutor(2) as pool:
                scored = list(pool.map(lambda v: (counter.one(v, select[0]), v), draws))
            best = max(scored, key=lambda s: s[0])[1]
        else:
            best = dict(counter.written)
        best_total = sum(counter.per_seed(best, select))
        print(f"{'random: best' if draws else 'as written:'} {json.dumps(best)}: {best_total} over seeds {select}", flush=True)
        for step in range(args.climb):
            trial = dict(best)
            for k in rng.sample(sorted(RANGES), rng.choice([1, 2, 3])):
                lo, hi = RANGES[k]
                trial[k] = round(min(hi, max(lo, trial[k] + rng.gauss(0, 0.15 * (hi - lo)))), 3)
            total = sum(counter.per_seed(trial, select))
            if total > best_total:
                best, best_total = trial, total
                print(f"climb {step}: {json.dumps(best)}: {total}", flush=True)
        seeds = select + check
        written = counter.per_seed({}, seeds)
        found = counter.per_seed(best, seeds)
    finally:
        shutil.rmtree(work)
    name = os.path.splitext(os.path.basename(args.scenario))[0]
    commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True).stdout.strip()
    if subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"], capture_output=True, text=True).stdout.strip():
        commit += " (with uncommitted changes)"
    command = f"scripts/controller-search.py --random {args.random} --climb {args.climb} --rng {args.rng} --select {args.select} --check {args.check}" + (f" --out {args.out}" if args.out else "") + f" {args.scenario}"
    rows = "".join(f"| {s} | {'search' if s in select else 'check'} | {w} | {f} |\n" for s, w, f in zip(seeds, written, found))
    report = f"""# Controller search: {name}

Written by `{command}` at commit {commit} ({len(counter.counted)} evaluations of 5 trials × 20 episodes).
The search counted captures from the seeds marked `search`; the `check` seeds took no part in it.

Best values found:

```toml
{"".join(f"{k} = {v}" + chr(10) for k, v in best.items())}```

| seed | role | captures of 100, as written | captures of 100, best found |
|---:|---|---:|---:|
{rows}| all | | {sum(written)} | {sum(found)} |
| check seeds only | | {sum(w for s, w in zip(seeds, written) if s in check)} | {sum(f for s, f in zip(seeds, found) if s in check)} |
"""
    out = args.out or f"docs/results/controller-search-{name}.md"
    os.makedirs(os.path.dirname(out) or ".", exist_ok=True)
    with open(out, "w") as f:
        f.write(report)
    print(report)
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
