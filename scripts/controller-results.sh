#!/usr/bin/env bash
# The controller's evaluation: `orchestrator eval` (5 trials x 20 episodes) of every 4v1 scenario
# with pure-pursuit pursuers and of its Boids + Apollonius twins, and the 1v1 paper presets, into
# docs/results/controller.md, with one trajectory plot per scenario (the first captured episode
# of trial 1, else its first episode) in docs/results/plots/. Each scenario is also flown
# kinematically (`--flight kinematic`: every UAV at its commanded velocity), which separates what
# a strategy does from what the airframes let it do; its captures are the summary's third column.
# Each scenario with the module on is also flown with `[controller] face_brake_s` at 0 and at 0.6,
# and with `course_speed` at "top" and "commanded" (overriding what it sets), the summary's last
# two columns.
# Each scenario's section ends with `orchestrator approach` of its trial 1: when the pursuers came
# close, how low the evader flew, and where the captures happened.
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build --release --workspace --bins
out=docs/results
runs=$(mktemp -d)
trap 'rm -rf "$runs"' EXIT
mkdir -p "$out/plots"
scenarios=(paper-4v1-linear paper-4v1-linear-boids paper-4v1-random paper-4v1-random-boids
           4v1-fast-evader 4v1-fast-evader-boids 4v1-fast-evader-corner 4v1-fast-evader-cap paper-1v1-linear
           paper-1v1-linear-boids paper-1v1-random)
{
    echo "# Controller evaluation"
    echo
    echo "Written by \`scripts/controller-results.sh\` at commit $(git rev-parse --short HEAD) on"
    echo "$(nproc) cores ($(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | sed 's/^ //')). Every table is"
    echo "\`orchestrator eval scenarios/<name>.toml\` (5 trials × 20 episodes, seeds derived from the"
    echo "scenario's); the runs are deterministic, so the same commit gives the same tables. The column"
    echo "\"flown kinematically\" is the same evaluation with \`--flight kinematic\`: every UAV at its commanded velocity,"
    echo "no rotors or aerodynamics (tables of those runs are not kept here). The last column flies the"
    echo "scenarios that use the module with \`[controller] face_brake_s\` (the pursuers' speed toward"
    echo "each face cut short of it) off and at 0.6 s, and then with \`course_speed\` (the evader's"
    echo "speed at which the striker meets its course) at its top speed and at its estimated command's,"
    echo "whatever the scenario sets."
    echo
    echo "| scenario | captures of 100 | flown kinematically | face_brake_s 0 / 0.6 | course_speed top / commanded |"
    echo "|---|---:|---:|---:|---:|"
} > "$out/controller.md.head"
: > "$out/controller.md.body"
# overridden NAME KEY VALUE...: the captures of scenario NAME with `[controller] KEY` at each VALUE
# in turn, as "a / b".
overridden() {
    local name=$1 key=$2 value dir
    shift 2
    for value in "$@"; do
        sed "/^$key = /d; s/^\[controller\]/[controller]\n$key = $value/" "scenarios/$name.toml" > "$runs/$name-$key.toml"
        dir=$(./target/release/orchestrator eval "$runs/$name-$key.toml" --runs-dir "$runs" | sed -n 's/^run: //p' | tail -1)
        awk -F, 'NR > 1 { s += $3 } END { print s }' "$dir/eval.csv"
    done | paste -sd/ | sed 's|/| / |'
}
for name in "${scenarios[@]}"; do
    log=$(./target/release/orchestrator eval "scenarios/$name.toml" --runs-dir "$runs")
    dir=$(echo "$log" | sed -n 's/^run: //p' | tail -1)
    captures=$(awk -F, 'NR > 1 { s += $3 } END { print s }' "$dir/eval.csv")
    kinematic_log=$(./target/release/orchestrator eval "scenarios/$name.toml" --flight kinematic --runs-dir "$runs")
    kinematic_dir=$(echo "$kinematic_log" | sed -n 's/^run: //p' | tail -1)
    kinematic=$(awk -F, 'NR > 1 { s += $3 } END { print s }' "$kinematic_dir/eval.csv")
    braked=– course=–
    if grep -q '^apollonius_weight = [1-9]' "scenarios/$name.toml"; then
        braked=$(overridden "$name" face_brake_s 0.0 0.6)
        course=$(overridden "$name" course_speed '"top"' '"commanded"')
    fi
    echo "| \`$name\` | $captures | $kinematic | $braked | $course |" >> "$out/controller.md.head"
    episode=$(awk -F, 'NR > 1 && $3 == "capture" { print $2; exit }' "$dir/trial-1/episodes.csv")
    episode=${episode:-0}
    cp "$dir/trial-1/plots/arena0-episode$episode.png" "$out/plots/$name.png"
    cp "$dir/trial-1/plots/arena0-episode$episode-top.png" "$out/plots/$name-top.png"
    {
        echo
        sed 's/^# /## /' "$dir/eval.md"
        echo
        echo "Trial 1, episode $episode: ![x, y, z against time](plots/$name.png) ![top view](plots/$name-top.png)"
        echo
        # Where trial 1's time went: `orchestrator approach` of its recording.
        ./target/release/orchestrator approach "$dir/trial-1" | sed 's/^# /### /'
    } >> "$out/controller.md.body"
done
cat "$out/controller.md.head" "$out/controller.md.body" > "$out/controller.md"
rm "$out/controller.md.head" "$out/controller.md.body"
echo "wrote $out/controller.md"
