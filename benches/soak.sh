#!/usr/bin/env bash
# Soak: a long 1v1 run through every process, sampling each stage's resident memory (VmRSS) once
# a second, and the growth from when 10% of the ticks are done to the end; the target is < 1%.
# `benches/soak.sh [TICKS]` (default 10^7 ticks, minutes) writes benches/results/soak.md;
# `--quick` runs 10^5 ticks (seconds; CI uses it so that the soak cannot rot) and writes nothing
# under benches/results. The full run exits 1 if a stage grew by 1% or more; the quick one only
# reports it (10^5 ticks are within the allocator's warm-up: physics' resident memory settles over
# the first thousand episodes, its resets cloning the pristine world).
#
# The scenario: the smoke scenario with both UAVs hovering apart, so that every episode lasts
# exactly max_s (20 s = 960 ticks) and the tick count is the episode budget times 960.
set -euo pipefail
cd "$(dirname "$0")/.."

quick=0
ticks=10000000
case "${1:-}" in
  --quick) quick=1; ticks=100000 ;;
  "") ;;
  *) ticks=$1 ;;
esac
per_episode=960
episodes=$(( (ticks + per_episode - 1) / per_episode ))

cargo build --release --workspace --bins
work=$(mktemp -d)
trap 'kill "$run" 2>/dev/null || true; rm -rf "$work"' EXIT
sed -e "s/^episodes = .*/episodes = $episodes\nrecord = false/" -e 's/^max_s = .*/max_s = 20.0/' \
    -e 's/^brain = .*/brain = "hover"/' -e 's/^initial_speed = .*/initial_speed = [0.0, 0.0]/' \
    scenarios/smoke.toml > "$work/soak.toml"

./target/release/orchestrator up "$work/soak.toml" --runs-dir "$work/runs" > "$work/out.log" 2>&1 &
run=$!
began=$(date +%s)
warm_at=$(( episodes / 10 ))
: > "$work/rss.csv"
warm=""
while kill -0 "$run" 2>/dev/null; do
  done_episodes=$(grep -c '^episode ' "$work/out.log" || true)
  sample=""
  for pid in $(pgrep -P "$run" || true); do
    name=$(cat "/proc/$pid/comm" 2>/dev/null || true)
    rss=$(awk '/^VmRSS:/ { print $2 }' "/proc/$pid/status" 2>/dev/null || true)
    [ -n "$name" ] && [ -n "$rss" ] && sample="$sample $name-$pid=$rss"
  done
  [ -n "$sample" ] && echo "$done_episodes$sample" >> "$work/rss.csv"
  if [ -z "$warm" ] && [ "$done_episodes" -ge "$warm_at" ] && [ -n "$sample" ]; then warm=$sample; fi
  sleep 1
done
wait "$run" || { cat "$work/out.log"; echo "the soak run failed"; exit 1; }
took=$(( $(date +%s) - began ))
last=$(tail -n 1 "$work/rss.csv" | cut -d' ' -f2-)
[ -n "$warm" ] || warm=$(head -n 1 "$work/rss.csv" | cut -d' ' -f2-)

report=$(
  echo "| process | RSS at 10% (KiB) | RSS at the end (KiB) | growth |"
  echo "|---|---:|---:|---:|"
  for entry in $warm; do
    key=${entry%%=*}; before=${entry#*=}
    after=$(printf '%s\n' $last | sed -n "s/^$key=//p")
    [ -n "$after" ] || continue
    awk -v k="${key%-*}" -v a="$before" -v b="$after" 'BEGIN { printf "| %s | %d | %d | %+.2f%% |\n", k, a, b, 100 * (b - a) / a }'
  done
)
echo "$report"
worst=$(printf '%s\n' "$report" | sed -n 's/.*| \([-+0-9.]*\)% |$/\1/p' | sort -g | tail -n 1)
echo "$ticks ticks ($episodes episodes) in $took s; largest growth $worst%"
if [ $quick = 0 ]; then
  {
    echo "# Soak"
    echo
    echo "\`benches/soak.sh $ticks\` at commit $(git rev-parse --short HEAD), $(date -u +%Y-%m-%d), $(nproc) cores"
    echo "($(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | sed 's/^ //')): $ticks ticks of the 1v1 pipeline"
    echo "($episodes episodes of 960 ticks, both UAVs hovering) in $took s. Resident memory (VmRSS) of every"
    echo "stage, sampled once a second, from when 10% of the episodes were done to the end; the target is"
    echo "growth < 1%."
    echo
    echo "$report"
    echo
    echo "Every sample (episodes done, then \`process-pid=KiB\` per stage): [\`soak-rss.txt\`](soak-rss.txt)."
  } > benches/results/soak.md
  cp "$work/rss.csv" benches/results/soak-rss.txt
  echo "wrote benches/results/soak.md and soak-rss.txt"
fi
if ! awk -v w="$worst" 'BEGIN { exit (w < 1.0) ? 0 : 1 }'; then
  echo "a stage grew by 1% or more"
  [ $quick = 1 ] || exit 1
fi
