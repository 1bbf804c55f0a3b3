#!/usr/bin/env bash
# The benchmark suite: physics throughput, the lockstep tick through real processes against the
# same stages in one process, pipeline throughput at 1, 16 and 64 arenas, allocations per tick,
# peak memory per process, hop latency per payload size against two other transports, learner
# updates/s and actor inference latency, and steps/s through the Python environments.
# Writes benches/results/latest.md and latest.json. `--quick` runs each case briefly and writes
# nothing under benches/results (CI uses it so that the suite cannot rot; its figures are not for
# quoting).
#
# Method: the process tick is the wall time between consecutive commands arriving at physics
# (`orchestrator up --timing`), i.e. one full physics → policies → controller → physics round,
# physics' own step included; the in-process tick is the same stages called in one loop
# (benches/benches/inprocess.rs). Recording is off in every case. Nothing is pinned.
set -euo pipefail
cd "$(dirname "$0")/.."
root=$PWD

quick=0
[ "${1:-}" = "--quick" ] && quick=1
if [ $quick = 1 ]; then episodes=2; max_s=2.0; ticks=500; bench_flag=--quick; else episodes=200; max_s=10.0; ticks=50000; bench_flag=; fi

cargo build --release --workspace --bins
cargo bench --no-run -p boidspe-benches >/dev/null 2>&1 || cargo bench --no-run -p boidspe-benches

work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT

source benches/tick-lib.sh
variant smoke 1v1 1
variant 4v1-fast-evader 4v1 1
variant 4v1-fast-evader 4v1x16 16
variant smoke 1v1x16 16
variant smoke 1v1x64 64

# In-process tick: prints "p50 p99 ticks_per_s allocs_per_tick".
inprocess_tick() {
  local line
  line=$(cargo bench -q -p boidspe-benches --bench inprocess -- "$work/$1.toml" "$2" 2>/dev/null | tail -n 1)
  for key in p50_us p99_us ticks_per_s allocs_per_tick; do
    printf '%s ' "$(printf '%s\n' "$line" | sed -n "s/.*$key=\([0-9.]*\).*/\1/p")"
  done
  echo
}

read -r p1_50 p1_99 p1_rate p1_step p1_switches <<<"$(process_tick 1v1)"
read -r i1_50 i1_99 i1_rate i1_allocs <<<"$(inprocess_tick 1v1 "$ticks")"
# Every process of the run on one core: sched_yield then hands the core straight to the next stage.
read -r pin_50 pin_99 pin_rate pin_step pin_switches <<<"$(process_tick 1v1 "taskset -c 0")"
read -r p4_50 p4_99 p4_rate p4_step p4_switches <<<"$(process_tick 4v1)"
read -r i4_50 i4_99 i4_rate _ <<<"$(inprocess_tick 4v1 "$ticks")"
read -r p16_50 p16_99 p16_rate p16_step p16_switches <<<"$(process_tick 4v1x16)"
read -r i16_50 i16_99 i16_rate _ <<<"$(inprocess_tick 4v1x16 $((ticks / 10)))"
read -r _ _ t16_rate _ <<<"$(process_tick 1v1x16)"
read -r _ _ t64_rate _ <<<"$(process_tick 1v1x64)"
physics_table=$(cargo bench -q -p boidspe-benches --bench physics -- $bench_flag 2>/dev/null | grep '^|')
# "UAVs ticks/s" per row of a table of the physics benchmark's shape.
table_rates() { printf '%s\n' "$1" | awk -F'|' '$2 ~ /^ *[0-9]+ *$/ { printf "%d %s\n", $2, $3 }'; }
rates_json() { printf '%s\n' "$1" | awk 'BEGIN { printf "{"; sep = "" } NF == 2 { printf "%s\"%s\": %s", sep, $1, $2; sep = ", " } END { printf "}" }'; }
physics_rates=$(table_rates "$physics_table")
# The side-by-side: PyBullet doing gym-pybullet-drones' per-step work (benches/pybullet), where
# `./scripts/setup.sh --pybullet` installed it. The script checks itself against data/pybullet
# first and times nothing unless that passes.
if .venv/bin/python -c 'import pybullet' >/dev/null 2>&1; then
  pybullet_out=$(.venv/bin/python benches/pybullet/cf2x_rate.py rate $bench_flag 2>&1) ||
    { printf '%s\n' "$pybullet_out" >&2; echo "benches/run.sh: benches/pybullet/cf2x_rate.py failed" >&2; exit 1; }
  pybullet_rates=$(table_rates "$(printf '%s\n' "$pybullet_out" | grep '^|')")
  pybullet_json=$(rates_json "$pybullet_rates")
  pybullet_section="PyBullet 3.2.7 in Python doing gym-pybullet-drones' work per step (\`benches/pybullet/cf2x_rate.py\`,
checked first against \`data/pybullet\`): the same drones, layout and commands, ground effect,
drag and downwash on, one thread. Control ticks per second:

| UAVs | this physics | PyBullet | this physics / PyBullet |
|---:|---:|---:|---:|
$(join <(printf '%s\n' "$physics_rates" | sort -k1,1) <(printf '%s\n' "$pybullet_rates" | sort -k1,1) | sort -n |
  awk '{ printf "| %s | %s | %s | %.0f× |\n", $1, $2, $3, $2 / $3 }')"
else
  pybullet_json=null
  pybullet_section="Not measured: PyBullet is not installed here (\`./scripts/setup.sh --pybullet\` puts it into .venv)."
fi
# Through Python: the Gymnasium and PettingZoo envs of python/ (installed by ./scripts/setup.sh).
python_out=$(.venv/bin/python benches/python_env.py $bench_flag --json "$work/python.json") ||
  { echo "benches/run.sh: benches/python_env.py failed" >&2; exit 1; }
python_table=$(printf '%s\n' "$python_out" | grep '^|')
python_json=$(cat "$work/python.json")
learner_line=$(cargo bench -q -p boidspe-benches --bench learner -- $bench_flag 2>/dev/null | tail -n 1)
learner_field() { printf '%s\n' "$learner_line" | sed -n "s/.*$1=\([0-9.]*\).*/\1/p"; }
ddpg_rate=$(learner_field ddpg_updates_per_s)
td3_rate=$(learner_field td3_updates_per_s)
sac_rate=$(learner_field sac_updates_per_s)
flat_50=$(learner_field inference_flat_p50_us)
flat_99=$(learner_field inference_flat_p99_us)
burn_50=$(learner_field inference_burn_p50_us)
burn_99=$(learner_field inference_burn_p99_us)
hop_csv=$(cargo bench -q -p boidspe-benches --bench hop -- $bench_flag 2>/dev/null | grep -E '^[a-z0-9+-]+,[0-9]')
hop_table=$(printf '%s\n' "$hop_csv" | awk -F, '{ printf "| %s | %s | %s | %s | %s | %s |\n", $1, $2, $3, $4, $5, $6 }')
hop_json=$(printf '%s\n' "$hop_csv" | awk -F, 'BEGIN { sep = "" } { printf "%s\n    {\"transport\": \"%s\", \"payload_bytes\": %s, \"p50_us\": %s, \"p99_us\": %s, \"p999_us\": %s, \"max_us\": %s}", sep, $1, $2, $3, $4, $5, $6; sep = "," }')

ratio() { awk -v a="$1" -v b="$2" 'BEGIN { if (b > 0) printf "%.2f", a / b; else print "nan" }'; }
minus() { awk -v a="$1" -v b="$2" 'BEGIN { printf "%.1f", a - b }'; }
simrate() { awk -v r="$1" -v n="$2" 'BEGIN { printf "%.0f", r * n / 48 }'; }

commit=$(git rev-parse --short HEAD 2>/dev/null || echo unknown)
cpu=$(sed -n 's/^model name[[:space:]]*: //p' /proc/cpuinfo | head -n 1)
kernel=$(uname -r)
load=$(cut -d' ' -f1-3 /proc/loadavg)
cores=$(nproc)
mode=$([ $quick = 1 ] && echo quick || echo full)
results=benches/results
[ $quick = 1 ] && results=$work/results
mkdir -p "$results"

cat > "$results/latest.json" <<EOF
{
  "mode": "$mode",
  "commit": "$commit",
  "machine": {"cpu": "$cpu", "cores": $cores, "kernel": "$kernel", "load": "$load"},
  "tick_1v1_p50_us": $p1_50,
  "tick_1v1_p99_us": $p1_99,
  "tick_1v1_inprocess_p50_us": $i1_50,
  "tick_1v1_inprocess_p99_us": $i1_99,
  "tick_1v1_one_core_p50_us": $pin_50,
  "tick_1v1_one_core_p99_us": $pin_99,
  "tick_4v1_p50_us": $p4_50,
  "tick_4v1_p99_us": $p4_99,
  "tick_4v1_inprocess_p50_us": $i4_50,
  "tick_4v1_16arenas_p50_us": $p16_50,
  "tick_4v1_16arenas_p99_us": $p16_99,
  "tick_4v1_16arenas_inprocess_p50_us": $i16_50,
  "tick_1v1_step_p50_us": $p1_step,
  "tick_1v1_switches_per_tick": $p1_switches,
  "tick_1v1_one_core_step_p50_us": $pin_step,
  "tick_1v1_one_core_switches_per_tick": $pin_switches,
  "tick_4v1_step_p50_us": $p4_step,
  "tick_4v1_switches_per_tick": $p4_switches,
  "tick_4v1_16arenas_step_p50_us": $p16_step,
  "tick_4v1_16arenas_switches_per_tick": $p16_switches,
  "ticks_per_s_1arena": $p1_rate,
  "ticks_per_s_16arenas": $t16_rate,
  "ticks_per_s_64arenas": $t64_rate,
  "allocs_per_tick": $i1_allocs,
  "physics_ticks_per_s": $(rates_json "$physics_rates"),
  "pybullet_ticks_per_s": $pybullet_json,
  "learner_updates_per_s_ddpg": $ddpg_rate,
  "learner_updates_per_s_td3": $td3_rate,
  "learner_updates_per_s_sac": $sac_rate,
  "inference_flat_p50_us": $flat_50,
  "inference_flat_p99_us": $flat_99,
  "inference_burn_p50_us": $burn_50,
  "inference_burn_p99_us": $burn_99,
  "python_envs": $python_json,
  "peak_rss_kib_4v1": $(cat "$work/4v1.memory.json"),
  "hop_oneway": [$hop_json
  ]
}
EOF

cat > "$results/latest.md" <<EOF
# Benchmarks ($mode)

Commit $commit · $cpu · $cores cores · Linux $kernel · load $load at the end.
Regenerate: \`benches/run.sh\` (\`--quick\` for the brief version CI runs).

## Lockstep tick

Wall time between consecutive commands arriving at physics, recording off; the in-process
reference calls the same stages in one loop of one thread.

| case | processes p50 / p99 (µs) | in process p50 / p99 (µs) | overhead (p50) |
|---|---|---|---|
| 1v1, 1 arena | $p1_50 / $p1_99 | $i1_50 / $i1_99 | $(ratio "$p1_50" "$i1_50")× |
| 1v1, every process on core 0 (\`taskset -c 0\`) | $pin_50 / $pin_99 | $i1_50 / $i1_99 | $(ratio "$pin_50" "$i1_50")× |
| 4v1, 1 arena | $p4_50 / $p4_99 | $i4_50 / $i4_99 | $(ratio "$p4_50" "$i4_50")× |
| 4v1, 16 arenas | $p16_50 / $p16_99 | $i16_50 / $i16_99 | $(ratio "$p16_50" "$i16_50")× |

## Where the tick goes

Physics' step: from the commands' arrival to the next frame's publication (stepping, judging,
rewards, writing the frame). The rest of the tick is the frame's way through the policies and the
controller back to physics: three hops and the work of those stages. Context switches: those of
every process of the run (\`/proc/<pid>/status\`, voluntary and not) over the run, per tick.

| case | tick p50 (µs) | physics' step p50 (µs) | the rest, p50 − step p50 (µs) | in process p50 (µs) | context switches per tick |
|---|---:|---:|---:|---:|---:|
| 1v1, 1 arena | $p1_50 | $p1_step | $(minus "$p1_50" "$p1_step") | $i1_50 | $p1_switches |
| 1v1, every process on core 0 | $pin_50 | $pin_step | $(minus "$pin_50" "$pin_step") | $i1_50 | $pin_switches |
| 4v1, 1 arena | $p4_50 | $p4_step | $(minus "$p4_50" "$p4_step") | $i4_50 | $p4_switches |
| 4v1, 16 arenas | $p16_50 | $p16_step | $(minus "$p16_50" "$p16_step") | $i16_50 | $p16_switches |

## Pipeline throughput (1v1, processes)

| arenas | ticks/s | simulated s per wall s |
|---:|---:|---:|
| 1 | $p1_rate | $(simrate "$p1_rate" 1) |
| 16 | $t16_rate | $(simrate "$t16_rate" 16) |
| 64 | $t64_rate | $(simrate "$t64_rate" 64) |

## Allocations

In-process 1v1 loop: $i1_allocs heap allocations per tick (\`allocs_per_tick\`). Ten of them are
rapier 0.36's own, inside \`PhysicsPipeline::step\` (2 per physics step, 5 steps a tick); the rest is
the world copy at each episode reset. The tick's own code adds none
(\`services/physics/tests/no_alloc.rs\` checks it against bare rapier steps).

## Hop latency

One-way latency (round trip / 2) of a ping-pong between two processes (iceoryx2: the project's
bus, the receiver blocking on its listener with a stage's timeouts; a Unix socket carrying serde/bincode messages) and
between two threads (crossbeam channels). The sender writes every byte of the payload each hop.
Method in \`benches/benches/hop.rs\`.

| transport | payload (bytes) | p50 (µs) | p99 (µs) | p99.9 (µs) | max (µs) |
|---|---:|---:|---:|---:|---:|
$hop_table

## Memory

Peak resident memory (VmHWM) of every process of the 4v1 run, KiB, read just before the stop:
\`$(cat "$work/4v1.memory.json")\`

## Physics alone (one arena, one thread, every aero effect on)

$physics_table

## Beside PyBullet

$pybullet_section

## Through Python (Gymnasium, PettingZoo)

Random actions (drawn beforehand) through \`boidspe.make_vec\` (scenarios/python-1v1-slow.toml)
and \`boidspe.make_parallel\` (scenarios/python-4v1.toml, a step moves all four pursuers), each a
step of every arena; an env step is one arena's. Beside them the same run with a hover policy
process in Python's place (\`orchestrator up --timing\`): the difference per step is what the
Python boundary costs (the observations, the arrays, the env's bookkeeping). PyBullet: one world
of the same drones (2 for 1v1, 5 for 4v1) doing gym-pybullet-drones' per-step work, stepped one
env after the other as a SyncVectorEnv does on one core, so its env steps/s do not grow with the
arenas. Method in \`benches/python_env.py\`.

$python_table

## Learner and actor

The default networks for a 1v1 observation (actor 28 → 64 → 64 → 3, critics 31 → 64 → 64 → 1),
burn 0.22.1 on Flex, batch 256, one update = critic and actor step and the target updates (TD3:
two critics, the actor every second update; SAC: two critics, a Gaussian actor, the temperature).
Method in \`benches/benches/learner.rs\`; \`--hidden N --batch B\` measures other sizes.

| | DDPG | TD3 | SAC |
|---|---:|---:|---:|
| updates/s | $ddpg_rate | $td3_rate | $sac_rate |

One observation through the actor (warm caches), µs:

| forward pass | p50 | p99 |
|---|---:|---:|
| flat f32 (the policy process's) | $flat_50 | $flat_99 |
| burn Flex | $burn_50 | $burn_99 |
EOF
# An empty figure (a case that printed nothing) would leave the JSON broken: fail instead.
python3 -c 'import json, sys; json.load(open(sys.argv[1]))' "$results/latest.json" || { echo "benches/run.sh: $results/latest.json is not valid JSON" >&2; exit 1; }
cat "$results/latest.md"
