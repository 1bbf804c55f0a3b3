#!/usr/bin/env bash
# Scale on one machine: environment steps/s and learner updates/s of scenarios/scale-1v1.toml
# with 1, 2 and 4 rollout pipelines of 4 arenas each (so the work per pipeline stays the same),
# in the learner's deterministic mode (the pipelines meet the learner every 48 ticks) and in its
# throughput mode (they run free). Writes benches/results/scale.md and scale.json. `--quick`
# runs each case briefly and writes nothing under benches/results (CI uses it so that the script
# cannot rot; its figures are not for quoting).
#
# Method: steps are the transitions the learner took from every input (`inputs.csv`: one per
# arena per tick), updates its last count (`learning.csv`), both over the wall time from the
# run's start to its last training episode (`wall.csv`); the evaluation after training is not
# counted. Nothing is pinned.
set -euo pipefail
cd "$(dirname "$0")/.."
quick=0
[ "${1:-}" = "--quick" ] && quick=1
if [ $quick = 1 ]; then per_pipeline=2; max_s=2.0; else per_pipeline=24; max_s=10.0; fi
cargo build --release --workspace --bins
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT

rows=""
json=""
for mode in deterministic throughput; do
    for n in 1 2 4; do
        name="scale-$mode-$n"
        sed -e "s/^name = .*/name = \"$name\"/" -e "s/^pipelines = .*/pipelines = $n/" -e "s/^count = .*/count = 4/" \
            -e "s/^episodes = .*/episodes = $((per_pipeline * n))\neval_trials = 1\neval_episodes = 1/" \
            -e "s/^max_s = .*/max_s = $max_s/" -e "s/^\[learner\]/[learner]\nmode = \"$mode\"/" \
            scenarios/scale-1v1.toml > "$work/$name.toml"
        dir=$(./target/release/orchestrator up "$work/$name.toml" --runs-dir "$work/runs" | sed -n 's/^run: //p' | tail -n 1)
        wall=$(tail -n 1 "$dir/wall.csv" | cut -d, -f2)
        steps=$(awk -F, 'NR > 1 { s += $6 } END { print s }' "$dir/inputs.csv")
        updates=$(tail -n 1 "$dir/learning.csv" | cut -d, -f3)
        read -r steps_per_s updates_per_s <<<"$(awk -v s="$steps" -v u="$updates" -v w="$wall" 'BEGIN { printf "%.0f %.0f", s / w, u / w }')"
        rows="$rows| $mode | $n | $((4 * n)) | $steps | $updates | $wall | $steps_per_s | $updates_per_s |
"
        json="$json${json:+,}
    {\"mode\": \"$mode\", \"pipelines\": $n, \"arenas\": $((4 * n)), \"steps\": $steps, \"updates\": $updates, \"wall_s\": $wall, \"steps_per_s\": $steps_per_s, \"updates_per_s\": $updates_per_s}"
    done
done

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
  ]
}
EOF
cat > "$results/scale.md" <<EOF
# Scale on one machine: rollout pipelines feeding one learner

\`benches/scale.sh$([ $quick = 1 ] && echo " --quick")\` at commit $(git rev-parse --short HEAD), $(date -u +%Y-%m-%d), on $machine.
scenarios/scale-1v1.toml (1v1, DDPG over the module, 4 arenas per pipeline, $per_pipeline episodes of
at most $max_s s per pipeline). Steps: transitions the learner took (one per arena per tick);
rates over the training's wall time (evaluation not counted).

| learner mode | pipelines | arenas | steps | updates | wall s | steps/s | updates/s |
|---|---:|---:|---:|---:|---:|---:|---:|
$rows
EOF
cat "$results/scale.md"
