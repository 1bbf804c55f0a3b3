#!/usr/bin/env bash
# The lockstep tick of two commits side by side on this machine. Builds each (release, in a
# worktree of its own, or in place for this checkout's clean HEAD; the two share one target
# folder, so only the workspace's own crates build twice, and a commit compared with itself
# builds once), then runs every case RUNS times per
# commit, the two commits' runs interleaved so that
# the machine's drift (a noisy VM moves a median by up to 2× within minutes) falls on both alike.
# The scenarios are this checkout's, as benches/run.sh makes them (1 arena, recording off).
# Prints every run's tick p50 / p99, physics' step p50 and context switches per tick, then the
# median of each over the runs.
#
# Usage: benches/compare.sh REV_A REV_B [RUNS]   (RUNS: 5 unless given)
# The target folder is $CARGO_TARGET_DIR, else target/compare. With this checkout's own target
# folder, the last compared commit's workspace crates can look up to date to the next build here
# (see the worktrees' comment below).
set -euo pipefail
cd "$(dirname "$0")/.."
root=$PWD
if [ $# -lt 2 ] || [ $# -gt 3 ]; then
  echo "usage: benches/compare.sh REV_A REV_B [RUNS]" >&2
  exit 2
fi
runs=${3:-5}
case $runs in '' | *[!0-9]* | 0) echo "benches/compare.sh: RUNS must be a positive whole number, not \`$runs\`" >&2; exit 2 ;; esac
revs=("$1" "$2")
commits=()
for rev in "${revs[@]}"; do
  commit=$(git rev-parse --verify --quiet "$rev^{commit}") || { echo "benches/compare.sh: \`$rev\` is not a commit here" >&2; exit 2; }
  commits+=("$(git rev-parse --short "$commit")")
done
# A and B name the sides, so that a commit compared with itself still gives two rows.
sides=("A ${commits[0]}" "B ${commits[1]}")
target=${CARGO_TARGET_DIR:-$root/target/compare}

work=$(mktemp -d)
cleanup() {
  for tree in "$work"/tree-*; do
    [ -d "$tree" ] && git worktree remove --force "$tree"
  done
  rm -rf "$work"
}
trap cleanup EXIT

# The worktrees are made just before their builds, and not kept: cargo tells a workspace crate's
# build up to date by the files' times, not their paths, so a kept tree older than the other
# commit's build would be taken for built.
# The checkout itself, when a side is its HEAD and nothing tracked is changed: built in place, so
# that a target folder that already holds the checkout's build (CI's) builds nothing again.
head=$(git rev-parse --short HEAD)
clean=$([ -z "$(git status --porcelain --untracked-files=no)" ] && echo yes || true)
for side in 0 1; do
  commit=${commits[$side]}
  [ -d "$work/bin-$commit" ] && continue
  if [ "$commit" = "$head" ] && [ -n "$clean" ]; then
    tree=$root
  else
    tree=$work/tree-$side
    git worktree add --quiet --detach "$tree" "$commit"
  fi
  (cd "$tree" && CARGO_TARGET_DIR=$target cargo build --quiet --release --workspace --bins)
  # The orchestrator starts the stages from beside itself: every binary of the build goes along.
  mkdir -p "$work/bin-$commit"
  find "$target/release" -maxdepth 1 -type f -executable -exec cp {} "$work/bin-$commit/" \;
done

episodes=200
max_s=10.0
source benches/tick-lib.sh
variant smoke 1v1 1
variant 4v1-fast-evader 4v1 1

echo "| case | side | run | tick p50 (µs) | tick p99 (µs) | physics' step p50 (µs) | context switches per tick |"
echo "|---|---|---:|---:|---:|---:|---:|"
for case in 1v1 4v1; do
  for run in $(seq "$runs"); do
    for side in 0 1; do
      orchestrator=$work/bin-${commits[$side]}/orchestrator
      read -r p50 p99 _ step switches <<<"$(process_tick "$case")"
      echo "| $case | ${sides[$side]} | $run | $p50 | $p99 | $step | $switches |" | tee -a "$work/rows"
    done
  done
done
echo
echo "Medians of $runs runs:"
echo
echo "| case | side | tick p50 (µs) | tick p99 (µs) | physics' step p50 (µs) | context switches per tick |"
echo "|---|---|---:|---:|---:|---:|"
median() { sort -g | awk '{ v[NR] = $1 } END { printf "%.1f", (NR % 2 ? v[(NR + 1) / 2] : (v[NR / 2] + v[NR / 2 + 1]) / 2) }'; }
for case in 1v1 4v1; do
  for side in 0 1; do
    rows=$(awk -F'|' -v c=" $case " -v k=" ${sides[$side]} " '$2 == c && $3 == k' "$work/rows")
    col() { printf '%s\n' "$rows" | awk -F'|' -v i="$1" '{ print $i + 0 }' | median; }
    echo "| $case | ${sides[$side]} | $(col 5) | $(col 6) | $(col 7) | $(col 8) |"
  done
done
