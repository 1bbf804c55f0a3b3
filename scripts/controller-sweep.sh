#!/usr/bin/env bash
# A one-at-a-time sweep of the `[controller]` values of a Boids + Apollonius scenario: each case
# below replaces one value of the scenario (its own or the default) and `orchestrator eval`
# (5 trials x 20 episodes, learning and exploration off) counts the outcomes of every episode.
# Five more cases rerun the scenario as written from other seeds, to show the noise, and two with
# longer episodes, to show whether what times out is caught later.
# The runs are deterministic, so the same commit gives the same table.
#
#   scripts/controller-sweep.sh [scenario.toml] [trials]
#
# writes docs/results/controller-sweep-<name>.md (default: scenarios/4v1-fast-evader-boids.toml).
set -euo pipefail
cd "$(dirname "$0")/.."
scenario=${1:-scenarios/4v1-fast-evader-boids.toml}
trials=${2:-5}
name=$(basename "$scenario" .toml)
grep -q '^\[controller\]' "$scenario" || { echo "$scenario has no [controller] section to vary" >&2; exit 2; }
grep -q '^seed = ' "$scenario" || { echo "$scenario has no top-level seed line for the seed rows to replace" >&2; exit 2; }
grep -q '^max_s = ' "$scenario" || { echo "$scenario has no [episode] max_s line for the episode-length rows to replace" >&2; exit 2; }
# The values each herding layout reads, around their defaults; the first row is the other layout.
if grep -q '^herding = "floor"' "$scenario"; then
    cases=("" 'herding = "corner"' "ring_radius = 1.0" "ring_radius = 1.6" "ring_height = 0.1" "ring_height = 0.4"
           "corner_inset = 0.7" "corner_inset = 1.3" "intercept_distance = 0.3")
else
    cases=("" 'herding = "floor"' "ring_radius = 0.4" "ring_radius = 1.0" "strike_ring_radius = 0.15"
           "strike_ring_radius = 0.5" "corner_inset = 0.3" "corner_inset = 0.7")
fi
cases+=("escape_distance = 1.0" "escape_distance = 3.0" "approach_radius = 0.15" "approach_radius = 0.5"
        "strike_coverage = 0.7" "strike_coverage = 0.95" "strike_distance = 0.1" "strike_distance = 0.2"
        "intercept_distance = 0.2" "intercept_distance = 0.7"
        "k1_separation = 0.0" "k1_separation = 1.0" "evader_lag_s = 0.0" "evader_lag_s = 0.3")
# The scenario as written from other seeds: the spread of these rows is the noise that every
# other row's count sits in.
cases+=("seed = 7" "seed = 14" "seed = 8" "seed = 3" "seed = 21")
# The scenario as written with longer episodes: whether what times out is caught later or never.
cases+=("max_s = 40.0" "max_s = 60.0")
cargo build --release --workspace --bins
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
out=docs/results/controller-sweep-$name.md
{
    echo "# Controller sweep: $name"
    echo
    echo "Written by \`scripts/controller-sweep.sh $scenario $trials\` at commit $(git rev-parse --short HEAD)."
    echo "Each row changes one \`[controller]\` value of \`$scenario\` and runs"
    echo "\`orchestrator eval\` ($trials trials × 20 episodes); the counts are episodes of all trials."
    echo "The \`seed\` rows run the scenario as written from other seeds: their spread is the noise"
    echo "that every other row's count sits in."
    echo "The \`max_s\` rows run it as written with longer episodes (the mean capture time then"
    echo "counts the later captures too)."
    echo
    echo "Evader crashes are the crashes in which the evader touched something (\`orchestrator eval\`'s"
    echo "own column, summed over the trials)."
    echo
    echo "| change | captures | timeouts | crashes | evader crashes | out of bounds | mean capture time (s) |"
    echo "|---|---:|---:|---:|---:|---:|---:|"
} > "$work/table.md"
for change in "${cases[@]}"; do
    variant="$work/$name.toml"
    key=${change%% =*}
    if [ "$key" = seed ] || [ "$key" = max_s ]; then
        # Not a [controller] value: the scenario's own line is replaced where it stands.
        sed -e "s/^$key = .*/$change/" "$scenario" > "$variant"
    elif [ -n "$change" ]; then
        # The changed key replaces the scenario's own line, right under [controller].
        sed -e "/^$key = /d" -e "s/^\[controller\]/[controller]\n$change/" "$scenario" > "$variant"
    else
        cp "$scenario" "$variant"
    fi
    log=$(./target/release/orchestrator eval "$variant" --trials "$trials" --episodes 20 --runs-dir "$work/runs")
    dir=$(echo "$log" | sed -n 's/^run: //p' | tail -1)
    # Whose crashes they were is eval's to say: its table's "Evader crashes" column, by name.
    evader_crashes=$(awk -F'|' '/^\| Trial \|/ { for (i = 1; i <= NF; i++) if ($i ~ /^ *Evader crashes *$/) c = i; next }
                                c && /^\| *[0-9]+ \|/ { s += $c } END { if (!c) exit 1; print s + 0 }' "$dir/eval.md") ||
        { echo "$dir/eval.md has no Evader crashes column" >&2; exit 1; }
    row=$(awk -F, -v evader="$evader_crashes" 'FNR > 1 { n[$3]++; if ($3 == "capture") { t += $5 } }
                   END { printf "%d | %d | %d | %d | %d | %s", n["capture"], n["timeout"], n["crash"], evader, n["out_of_bounds"],
                         n["capture"] ? sprintf("%.2f", t / n["capture"]) : "–" }' "$dir"/trial-*/episodes.csv)
    echo "| ${change:-(as written)} | $row |" >> "$work/table.md"
    rm -rf "$work/runs"
done
mkdir -p docs/results
cp "$work/table.md" "$out"
echo "wrote $out"
