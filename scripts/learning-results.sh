#!/usr/bin/env bash
# The learning results: trains the 1v1 pursuer with DDPG over the Apollonius module
# (scenarios/train-1v1-linear.toml) and without it (train-1v1-linear-no-module.toml), each then
# evaluated 5 x 20 by `up`, beside the scripted baselines of the same setting (pure pursuit,
# paper-1v1-linear.toml; the module alone, paper-1v1-linear-boids.toml), and the Python learner
# of examples/python-learner beside pure pursuit in its setting. Writes docs/results/learning.md
# and the learning curves into docs/results/plots/.
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build --release --workspace --bins
out=docs/results
runs=$(mktemp -d)
trap 'rm -rf "$runs"' EXIT
mkdir -p "$out/plots"
captures() { awk -F, 'NR > 1 { s += $3 } END { print s }' "$1"; }
{
    echo "# Learning results"
    echo
    echo "Written by \`scripts/learning-results.sh\` at commit $(git rev-parse --short HEAD) on"
    echo "$(nproc) cores ($(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | sed 's/^ //'))."
    echo "Training runs are deterministic (same commit, same weights); their wall times are this"
    echo "machine's, with nothing else running. Evaluation: 5 trials × 20 episodes, exploration off,"
    echo "capture 0.2 m held 5 s, 20 s limit."
    echo
    echo "| pursuer | training wall time (s) | 95% training capture rate (last 20 episodes) reached | captures of 100 in evaluation |"
    echo "|---|---:|---|---:|"
} > "$out/learning.md.head"
: > "$out/learning.md.body"
for name in paper-1v1-linear paper-1v1-linear-boids; do
    dir=$(./target/release/orchestrator eval "scenarios/$name.toml" --runs-dir "$runs" | sed -n 's/^run: //p' | tail -1)
    echo "| scripted: \`$name\` | – | – | $(captures "$dir/eval.csv") |" >> "$out/learning.md.head"
done
for name in train-1v1-linear train-1v1-linear-no-module; do
    began=$(date +%s.%N)
    log=$(./target/release/orchestrator up "scenarios/$name.toml" --runs-dir "$runs")
    ended=$(date +%s.%N)
    dir=$(echo "$log" | sed -n 's/^run: //p' | tail -1)
    train_s=$(awk -F, 'END { print $3 }' "$dir/curve.csv")
    reached=$(echo "$log" | sed -n 's/^95% capture rate over [^:]*: //p')
    echo "| learned: \`$name\` | $train_s | $reached | $(captures "$dir/eval/eval.csv") |" >> "$out/learning.md.head"
    cp "$dir/learning-curve.png" "$out/plots/$name-curve.png"
    {
        echo
        echo "## \`$name\`"
        echo
        echo "\`orchestrator up scenarios/$name.toml\`: $(awk -v a="$began" -v b="$ended" 'BEGIN { printf "%.0f", b - a }') s in all, training and evaluation."
        echo "Last publication (role, version, updates, transitions, critic loss, actor loss):"
        echo "\`$(tail -1 "$dir/learning.csv")\`."
        echo
        echo "![learning curve](plots/$name-curve.png)"
        echo
        sed 's/^# /### /' "$dir/eval/eval.md"
    } >> "$out/learning.md.body"
done
# The Python learner (examples/python-learner/train-1v1.toml), beside pure pursuit in its setting.
./scripts/setup.sh > /dev/null
python_scenario=examples/python-learner/train-1v1.toml
sed 's/brain = "actor"/brain = "pure-pursuit"/; /^command = /d' "$python_scenario" > "$runs/python-setting-pure-pursuit.toml"
pursuit=$(./target/release/orchestrator eval "$runs/python-setting-pure-pursuit.toml" --trials 2 --episodes 20 --runs-dir "$runs" | sed -n 's/^run: //p' | tail -1)
began=$(date +%s.%N)
log=$(./target/release/orchestrator up "$python_scenario" --runs-dir "$runs")
ended=$(date +%s.%N)
dir=$(echo "$log" | sed -n 's/^run: //p' | tail -1)
cp "$dir/learning-curve.png" "$out/plots/python-learner-curve.png"
rate() { awk -F, -v from="$2" -v to="$3" 'NR > 1 && $1 > from && $1 <= to { n++; c += $5 } END { printf "%d of %d", c, n }' "$1"; }
episodes=$(($(wc -l < "$dir/curve.csv") - 1))
{
    echo
    echo "## The Python learner"
    echo
    echo "\`orchestrator up $python_scenario\` (AWR of a linear policy in numpy, \`learner.py\`): $(awk -v a="$began" -v b="$ended" 'BEGIN { printf "%.0f", b - a }') s in all."
    echo "The actor alone flies the pursuer (no module) at 0.5 m/s against the linear evader at 0.25 m/s;"
    echo "capture 0.2 m held 0.5 s, 10 s limit; an untrained actor hovers (its direction outputs start at 0)."
    echo
    echo "| | captures |"
    echo "|---|---:|"
    echo "| training, first 40 episodes (exploration on) | $(rate "$dir/curve.csv" 0 40) |"
    echo "| training, last 40 episodes (exploration on) | $(rate "$dir/curve.csv" $((episodes - 40)) "$episodes") |"
    echo "| evaluation of the trained actor, 2 × 20 | $(captures "$dir/eval/eval.csv") of 40 |"
    echo "| pure pursuit in the same setting, 2 × 20 (\`orchestrator eval\` with \`brain = \"pure-pursuit\"\`) | $(captures "$pursuit/eval.csv") of 40 |"
    echo
    echo "![learning curve](plots/python-learner-curve.png)"
} >> "$out/learning.md.body"
cat "$out/learning.md.head" "$out/learning.md.body" > "$out/learning.md"
rm "$out/learning.md.head" "$out/learning.md.body"
echo "wrote $out/learning.md"
