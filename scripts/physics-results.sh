#!/usr/bin/env bash
# Our cf2x against gym-pybullet-drones, into docs/results/physics.md: `physics fly` on every
# reference trajectory of data/pybullet, one tick at a time (each row predicted from the
# reference's previous one) and closed loop (our controller flying the same commands), with the
# largest deviation of each; then, where PyBullet is installed (./scripts/setup.sh --pybullet),
# benches/pybullet/reversal.py: a full-speed command reversed again and again, flown in both.
#   scripts/physics-results.sh [--out FILE]   (default docs/results/physics.md)
set -euo pipefail
cd "$(dirname "$0")/.."
out=docs/results/physics.md
while [ $# -gt 0 ]; do
    case "$1" in
        --out) out=$2; shift 2 ;;
        *) echo "physics-results: unknown option $1 (known: --out FILE)" >&2; exit 2 ;;
    esac
done
# The whole workspace, as every script builds it: one feature set, so nothing builds twice.
cargo build --release --workspace --bins
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
# `physics fly` prints one line: "max deviation from the reference: position P m, velocity V m/s,
# attitude A rad, angular velocity W rad/s"; the table keeps P, V and W.
deviation() {
    ./target/release/physics fly "$@" --out "$work/ours.csv" 2>&1 >/dev/null |
        sed -n 's/.*position \([^ ]*\) m, velocity \([^ ]*\) m\/s, attitude [^ ]* rad, angular velocity \([^ ]*\) rad\/s/\1 m | \2 m\/s | \3 rad\/s/p'
}
{
    echo "# Physics against gym-pybullet-drones"
    echo
    echo "Written by \`scripts/physics-results.sh\` at commit $(git rev-parse --short HEAD) on"
    echo "$(nproc) cores ($(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | sed 's/^ //')). The flights are"
    echo "deterministic: the same commit gives the same table on any machine."
    echo
    echo "## Reference trajectories (\`data/pybullet\`)"
    echo
    echo "Largest deviation over the file. One tick: each row predicted from the reference's previous"
    echo "row. Closed loop: our controller flies the reference's commands from its first state."
    echo
    echo "| file | mode | one tick: position | velocity | angular velocity | closed loop: position | velocity | angular velocity |"
    echo "|---|---|---:|---:|---:|---:|---:|---:|"
    for file in data/pybullet/*.csv; do
        name=$(basename "$file" .csv)
        case "$name" in
            *_pyb_gnd_drag_dw) mode=pyb-gnd-drag-dw ;;
            *_pyb) mode=pyb ;;
            *) echo "physics-results: $file: the name says neither _pyb nor _pyb_gnd_drag_dw" >&2; exit 1 ;;
        esac
        one_tick=$(deviation "$file" --mode "$mode" --one-tick)
        closed=$(deviation "$file" --mode "$mode")
        if [ -z "$one_tick" ] || [ -z "$closed" ]; then
            echo "physics-results: physics fly $file printed no deviation" >&2
            exit 1
        fi
        echo "| \`$name\` | \`$mode\` | $one_tick | $closed |"
    done
    echo
    echo "## A full-speed command reversed (\`benches/pybullet/reversal.py\`)"
    echo
    if [ -x .venv/bin/python ] && .venv/bin/python -c "import pybullet" >/dev/null 2>&1; then
        echo "One drone from rest at (0, 0, 1), commanded to ±0.65 m/s along y in turn, in PyBullet (with"
        echo "ground effect, drag and downwash) and in ours flying the same commands closed loop."
        echo
        .venv/bin/python benches/pybullet/reversal.py --physics target/release/physics
    else
        echo "Not run: PyBullet is not installed (\`./scripts/setup.sh --pybullet\`)."
    fi
} > "$work/physics.md"
mv "$work/physics.md" "$out"
echo "wrote $out"
