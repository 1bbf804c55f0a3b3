#!/usr/bin/env bash
# Scale: environment steps/s and learner updates/s of scenarios/scale-1v1.toml with 1, 2 and 4
# rollout pipelines of 4 arenas each (so the work per pipeline stays the same), in the learner's
# deterministic mode (the pipelines meet the learner every 48 ticks) and in its throughput mode
# (they run free); the 2-pipeline case again split across two iceoryx2 domains of this machine,
# as two hosts would have, the learner in one and the pipelines in the other, joined by the
# Zenoh link over loopback (`orchestrator up --role learner|rollout`); and the latency the bridge
# adds (benches/benches/bridge.rs). Writes benches/results/scale.md and scale.json. `--quick`
# runs each case briefly and writes nothing under benches/results (CI uses it so that the script
# cannot rot; its figures are not for quoting).
#
# Method: steps are the transitions the learner took from every input (`inputs.csv`: one per
# arena per tick), updates its last count (`learning.csv`), both over the wall time from the
# run's start to its last training episode (`wall.csv`; of the learner's host when split); the
# evaluation after training is not counted. Nothing is pinned.
set -euo pipefail
cd "$(dirname "$0")/.."
quick=0
[ "${1:-}" = "--quick" ] && quick=1
if [ $quick = 1 ]; then per_pipeline=2; max_s=2.0; else per_pipeline=24; max_s=10.0; fi
cargo build --release --workspace --bins
cargo build --release -p boidspe-link --features zenoh
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT

rows=""
json=""
# Appends the row of the run in $1 ($2: the hosts, $3: mode, $4: pipelines).
measure() {
    local dir=$1 hosts=$2 mode=$3 n=$4 wall steps updates steps_per_s updates_per_s
    wall=$(tail -n 1 "$dir/wall.csv" | cut -d, -f2)
    steps=$(awk -F, 'NR > 1 { s += $6 } END { print s }' "$dir/inputs.csv")
    updates=$(tail -n 1 "$dir/learning.csv" | cut -d, -f3)
    read -r steps_per_s updates_per_s <<<"$(awk -v s="$steps" -v u="$updates" -v w="$wall" 'BEGIN { printf "%.0f %.0f", s / w, u / w }')"
    rows="$rows| $mode | $hosts | $n | $((4 * n)) | $steps | $updates | $wall | $steps_per_s | $updates_per_s |
"
    json="$json${json:+,}
    {\"mode\": \"$mode\", \"hosts\": \"$hosts\", \"pipelines\": $n, \"arenas\": $((4 * n)), \"steps\": $steps, \"updates\": $updates, \"wall_s\": $wall, \"steps_per_s\": $steps_per_s, \"updates_per_s\": $updates_per_s}"
}
run_dir_of() { sed -n 's/^run: //p' | tail -n 1; }
for mode in deterministic throughput; do
    for n in 1 2 4 split; do
        pipelines=$n
        [ "$n" = split ] && pipelines=2
        name="scale-$mode-$n"
        sed -e "s/^name = .*/name = \"$name\"/" -e "s/^pipelines = .*/pipelines = $pipelines/" -e "s/^count = .*/count = 4/" \
            -e "s/^episodes = .*/episodes = $((per_pipeline * pipelines))\neval_trials = 1\neval_episodes = 1/" \
            -e "s/^max_s = .*/max_s = $max_s/" -e "s/^\[learner\]/[learner]\nmode = \"$mode\"/" \
            scenarios/scale-1v1.toml > "$work/$name.toml"
        if [ "$n" = split ]; then
            endpoint="tcp/127.0.0.1:$(python3 -c 'import socket; s = socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])')"
            ./target/release/orchestrator up "$work/$name.toml" --runs-dir "$work/learner" --role learner --listen "$endpoint" > "$work/learner.out" &
            learner=$!
            ./target/release/orchestrator up "$work/$name.toml" --runs-dir "$work/rollout" --role rollout --connect "$endpoint" > /dev/null
            wait $learner
            measure "$(run_dir_of < "$work/learner.out")" "2 domains, Zenoh" "$mode" 2
        else
            measure "$(./target/release/orchestrator up "$work/$name.toml" --runs-dir "$work/runs" | run_dir_of)" "1" "$mode" "$n"
        fi
    done
done

bridge_flag=
[ $quick = 1 ] && bridge_flag=--quick
bridge_csv=$(cargo bench -q -p boidspe-benches --bench bridge -- $bridge_flag 2>/dev/null | grep -E '^[a-z-]+,[0-9]')
# The bridge's share: each payload's one-way p50 and p99 less those within one domain.
bridge_table=$(printf '%s\n' "$bridge_csv" | awk -F, '
    $1 == "one-domain" { p50[$2] = $3; p99[$2] = $4 }
    $1 == "zenoh-bridge" { printf "| %s | %.1f / %.1f | %.1f / %.1f | %.1f |\n", $2, p50[$2], p99[$2], $3, $4, $3 - p50[$2] }')
bridge_json=$(printf '%s\n' "$bridge_csv" | awk -F, 'BEGIN { sep = "" } { printf "%s\n    {\"path\": \"%s\", \"payload_bytes\": %s, \"p50_us\": %s, \"p99_us\": %s, \"p999_us\": %s, \"max_us\": %s}", sep, $1, $2, $3, $4, $5, $6; sep = "," }')

results=benches/results
[ $quick = 1 ] && results=$work
machine="$(nproc) cores, $(sed -n 's/^model name\s*: //p' /proc/cpuinfo | head -n 1), $(uname -sr)"
mkdir -p "$results"
cat > "$results/scale.json" <<EOF
{
  "commit": "$(git rev-parse --short HEAD)",
  "machine": "$machine",
  "quick": $([ $quick = 1 ] && echo true || echo false),
  "cases": [$json
  ],
  "bridge_oneway": [$bridge_json
  ]
}
EOF
cat > "$results/scale.md" <<EOF
# Scale: rollout pipelines feeding one learner, on one host and across two

\`benches/scale.sh$([ $quick = 1 ] && echo " --quick")\` at commit $(git rev-parse --short HEAD), $(date -u +%Y-%m-%d), on $machine.
scenarios/scale-1v1.toml (1v1, DDPG over the module, 4 arenas per pipeline, $per_pipeline episodes of
at most $max_s s per pipeline). Steps: transitions the learner took (one per arena per tick);
rates over the training's wall time (evaluation not counted). Hosts "2 domains, Zenoh": the
learner (\`--role learner\`) and both pipelines (\`--role rollout\`) in two iceoryx2 domains of
this machine, as two hosts would have them, joined by the Zenoh link over loopback TCP.

| learner mode | hosts | pipelines | arenas | steps | updates | wall s | steps/s | updates/s |
|---|---|---:|---:|---:|---:|---:|---:|---:|
$rows
## The bridge's latency

One-way latency (round trip / 2, µs) of a ping-pong within one domain and between two domains
through their links (benches/benches/bridge.rs): one tick of one agent's transitions at 1 and
16 arenas (232 and 3,712 B) and the actor's weights (294,928 B); the bridge's share is the
difference of the p50s.

| payload (bytes) | one domain p50 / p99 | across the bridge p50 / p99 | bridge adds (p50) |
|---:|---:|---:|---:|
$bridge_table
EOF
python3 -c 'import json, sys; json.load(open(sys.argv[1]))' "$results/scale.json" || { echo "benches/scale.sh: $results/scale.json is not valid JSON" >&2; exit 1; }
cat "$results/scale.md"
