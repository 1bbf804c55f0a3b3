# The lockstep tick's shared shell functions, for benches/run.sh and benches/compare.sh, which
# set `work` (a scratch folder), `episodes` and `max_s` before they call these; `orchestrator`
# names the binary (by default this checkout's release build).
orchestrator=${orchestrator:-./target/release/orchestrator}

# A scenario from a ready one: recording off, `episodes` episodes of `max_s`, `arenas` arenas.
variant() { # source name arenas
  sed -e "s/^episodes = .*/episodes = $episodes/" -e "s/^max_s = .*/max_s = $max_s/" \
      -e "s/^\[run\]/[run]\nrecord = false\nstall_timeout_s = 60.0/" \
      -e "s/^\[episode\]/[arena]\ncount = $3\n\n[episode]/" "scenarios/$1.toml" > "$work/$2.toml"
}
json_field() { # file key
  sed -n "s/.*\"$2\": \([0-9.]*\).*/\1/p" "$1"
}

# Process tick: prints "p50 p99 ticks_per_s step_p50 switches_per_tick" (physics' own part of the
# tick, and the context switches of every process of the run per tick); keeps the run's
# memory.json as $work/$1.memory.json. A second argument runs the whole run under that command
# prefix (e.g. "taskset -c 0").
process_tick() {
  local out dir switches
  out=$(${2:-} "$orchestrator" up "$work/$1.toml" --runs-dir "$work/runs" --timing)
  dir=$(printf '%s\n' "$out" | sed -n 's/^run: //p' | tail -n 1)
  cp "$dir/memory.json" "$work/$1.memory.json"
  switches=$(sed 's/"[^"]*"://g' "$dir/switches.json" | tr -c '0-9\n' ' ' |
    awk -v t="$(json_field "$dir/timing.json" ticks)" '{ for (i = 1; i <= NF; i++) s += $i } END { printf "%.1f", (t > 0 ? s / t : 0) }')
  echo "$(json_field "$dir/timing.json" p50_us) $(json_field "$dir/timing.json" p99_us) $(json_field "$dir/timing.json" ticks_per_s)" \
    "$(json_field "$dir/timing.json" step_p50_us) $switches"
}
