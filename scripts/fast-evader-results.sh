#!/usr/bin/env bash
# Past the scripted ceiling: trains the learned residual over the floor layout against the 1.3x
# evader (`orchestrator up scenarios/train-4v1-fast-evader.toml`), then evaluates it frozen beside
# the scripted layout alone (scenarios/4v1-fast-evader-boids.toml, and with its striker meeting
# the evader's course at the evader's commanded speed) on the layout's ten seeds (those of
# docs/results/controller-refine-4v1-fast-evader-boids.md), 5 trials x 20 episodes each, into
# docs/results/fast-evader.md.
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build --release --workspace --bins
orch=./target/release/orchestrator
out=docs/results/fast-evader.md
runs=$(mktemp -d)
trap 'rm -rf "$runs"' EXIT
seeds=(13 7 14 8 3 21 5 11 17 29)
run_dir_of() { sed -n 's/^run: //p' | tail -1; }
t0=$(date +%s.%N)
trained=$("$orch" up scenarios/train-4v1-fast-evader.toml --runs-dir "$runs" | run_dir_of)
train_s=$(awk -v a="$t0" -v b="$(date +%s.%N)" 'BEGIN { printf "%.0f", b - a }')
# The trained actor, frozen: its team loads the run's weights and does not learn.
sed "s#^brain = \"actor\"#brain = \"actor\"\nweights = \"$trained/pursuer.weights\"\nlearn = false#" \
    scenarios/train-4v1-fast-evader.toml > "$runs/learned.toml"
grep -q '^learn = false' "$runs/learned.toml"
sed 's/^herding = "floor"$/&\ncourse_speed = "commanded"/' scenarios/4v1-fast-evader-boids.toml > "$runs/commanded.toml"
grep -q '^course_speed = "commanded"' "$runs/commanded.toml"
# captures SCENARIO SEED: the captures of the evaluation of SCENARIO with its seed set to SEED.
captures() {
    sed "s/^seed = .*/seed = $2/" "$1" > "$runs/seeded.toml"
    local dir
    dir=$("$orch" eval "$runs/seeded.toml" --runs-dir "$runs" | run_dir_of)
    awk -F, 'NR > 1 { s += $3 } END { print s }' "$dir/eval.csv"
}
rows="" scripted_all=0 commanded_all=0 learned_all=0
for seed in "${seeds[@]}"; do
    scripted=$(captures scenarios/4v1-fast-evader-boids.toml "$seed")
    commanded=$(captures "$runs/commanded.toml" "$seed")
    learned=$(captures "$runs/learned.toml" "$seed")
    scripted_all=$((scripted_all + scripted)) commanded_all=$((commanded_all + commanded)) learned_all=$((learned_all + learned))
    rows+="| $seed | $scripted | $commanded | $learned |"$'\n'
done
episodes=$((100 * ${#seeds[@]}))
{
    echo "# The learned residual against the 1.3× evader"
    echo
    echo "Written by \`scripts/fast-evader-results.sh\` at commit $(git rev-parse --short HEAD) on $(nproc) cores"
    echo "($(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | sed 's/^ //'))."
    echo
    echo "- **Learned**: \`orchestrator up scenarios/train-4v1-fast-evader.toml\` (four pursuers, each"
    echo "  flying 0.3 × its actor's action + the floor layout's command, the action giving way to the"
    echo "  striker within 0.5 m of the evader (\`[controller] policy_handover_m\`); DDPG, one learner for the four,"
    echo "  $(sed -n 's/^episodes = //p' scenarios/train-4v1-fast-evader.toml) training episodes, ${train_s} s with its own evaluation), then its actor frozen."
    echo "- **Scripted**: \`scenarios/4v1-fast-evader-boids.toml\`, the floor layout alone; and the same with"
    echo "  \`[controller] course_speed = \"commanded\"\` (the striker meets the evader's course at the evader's"
    echo "  estimated command speed, not its top speed: \`docs/controller.md\`)."
    echo "- Each cell: \`orchestrator eval\` with the scenario's seed set to the row's (5 trials × 20"
    echo "  episodes, exploration off); the three arms meet the same initial states. Capture: within 0.2 m"
    echo "  for 0.5 s; 20 s episodes; evader 0.65 m/s, pursuers 0.5 m/s."
    echo
    echo "| seed | scripted, captures of 100 | scripted, commanded course speed | learned, captures of 100 |"
    echo "|---:|---:|---:|---:|"
    printf '%s' "$rows"
    echo "| all ($episodes episodes) | $scripted_all | $commanded_all | $learned_all |"
    echo
    # The noise at the scripted layout's rate: sqrt(n p (1 - p)).
    awk -v n="$episodes" -v c="$scripted_all" 'BEGIN { p = c / n; printf "One standard deviation of a count of %d near p = %.2f is about %.0f captures.\n", n, p, sqrt(n * p * (1 - p)) }'
} > "$out"
echo "wrote $out"
