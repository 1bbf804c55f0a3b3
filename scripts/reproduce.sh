#!/usr/bin/env bash
# The paper's Tables 3–6, as far as this system can rerun them: trains 1v1 and 4v1 pursuers with
# self-play (scenarios/self-play-{1v1,4v1}.toml), the same pursuers without self-play (the same
# scenario with a linear evader throughout, as many episodes) and without the bio-inspired module,
# then evaluates them 5 trials × 20 episodes (1v1 against the linear, the random and the
# self-play-trained evader; the 1v1 pair again over 500 episodes against the last two) beside the
# scripted baselines; trains the 1-D self-play
# (scenarios/self-play-1d.toml) for the paper's Figs. 7–8; writes docs/reproduction.md (with the
# paper's published figures beside ours) and trajectory plots into docs/results/plots/.
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build --release --workspace --bins
orch=./target/release/orchestrator
out=docs/reproduction.md
plots=docs/results/plots
mkdir -p "$plots"
runs=$(mktemp -d)
# Kept when the script fails, for its logs.
trap 'if [ $? = 0 ]; then rm -rf "$runs"; else echo "runs kept in $runs" >&2; fi' EXIT
began_all=$(date +%s)
# The commit the runs are built from (the page names it, whatever is committed meanwhile).
commit=$(git rev-parse --short HEAD)
now() { date +%s.%N; }
took() { awk -v a="$1" -v b="$2" 'BEGIN { printf "%.0f", b - a }'; }
run_dir_of() { sed -n 's/^run: //p' | tail -1; }
# budget SETTING: the self-play scenario's step budget, as 500,000.
budget() { awk '$1 == "steps" && $2 == "=" { print $3 }' "scenarios/self-play-$1.toml" | sed ':a; s/\B[0-9]\{3\}\>/,&/; ta'; }
# A pursuer that learns alone is trained and flown as the learning results' task B
# (scenarios/train-1v1-linear-no-module.toml, docs/results/learning.md): relative positions in its
# unit, under its face brake, paid its capture hold's progress; its evaluation flies it so too.
task_b=scenarios/train-1v1-linear-no-module.toml
task_b_line() { grep -m1 "^$1 = " "$task_b"; }
alone_unit=$(task_b_line relative_unit_m)
alone_brake=$(task_b_line face_brake_s)
alone_hold_gain=$(task_b_line hold_gain)
task_b_episodes=$(task_b_line episodes | sed 's/.* = //')
declare -A alone_episodes

# --- Training -------------------------------------------------------------------------------
# train SETTING (1v1 or 4v1): self-play with scenarios/self-play-SETTING.toml, then the same
# pursuers without self-play (the same scenario, networks, rules and number of episodes; the
# pursuers learn throughout against an evader in uniform linear motion: the paper trains them "in a
# manner consistent with non-self-play experimental designs") and without the module.
declare -A dir secs episodes
# without_self_play SETTING NAME: the setting's self-play scenario with a linear evader throughout.
without_self_play() {
    sed -e '/^\[self_play\]/,/^$/d' -e "s/^name = .*/name = \"$2\"/" -e "s/^episodes = .*/episodes = ${episodes[$1]}/" "scenarios/self-play-$1.toml" |
        awk '/^role = "evader"/ { evader = 1 } evader && /^brain = / { $0 = "brain = \"linear\""; evader = 0 } { print }'
}
train() {
    local setting=$1 t0 kind
    t0=$(now)
    dir[sp-$setting]=$("$orch" up "scenarios/self-play-$setting.toml" --runs-dir "$runs" | run_dir_of)
    secs[sp-$setting]=$(took "$t0" "$(now)")
    episodes[$setting]=$(($(wc -l < "${dir[sp-$setting]}/episodes.csv") - 1))
    # 4v1's self-play episodes last up to 10 s, the pursuer alone's 20 s.
    if [ "$setting" = 1v1 ]; then alone_episodes[$setting]=$task_b_episodes; else alone_episodes[$setting]=$((episodes[$setting] / 2)); fi
    without_self_play "$setting" "train-$setting-no-self-play" > "$runs/no-self-play-$setting.toml"
    # DDPG without the module learns as the pursuer alone of docs/results/learning.md's task B: on
    # the evaluation's rules (a 5 s hold within 20 s), paid the hold's progress (`hold_gain`), under
    # the face brake; 1v1 for as many episodes as task B, 4v1 for about its self-play run's steps.
    without_self_play "$setting" "train-$setting-no-module" |
        sed -e 's/^policy_weight = .*/policy_weight = 1.0/' -e 's/^apollonius_weight = .*/apollonius_weight = 0.0/' \
            -e 's/^boids_weight = .*/boids_weight = 0.0/' -e '/^action_penalty = /d' -e "/^# Its action adds to the module's command/d" \
            -e "s/^\[learner\]$/&\n$alone_unit/" -e "s/^\[controller\]$/&\n$alone_brake/" -e "s/^\[reward\]$/&\n$alone_hold_gain/" \
            -e 's/^hold_s = .*/hold_s = 5.0/' -e 's/^max_s = .*/max_s = 20.0/' -e "s/^episodes = .*/episodes = ${alone_episodes[$setting]}/" \
            > "$runs/no-module-$setting.toml"
    grep -q "^$alone_brake" "$runs/no-module-$setting.toml" && grep -q "^$alone_hold_gain" "$runs/no-module-$setting.toml"
    for kind in no-self-play no-module; do
        t0=$(now)
        dir[$kind-$setting]=$("$orch" up "$runs/$kind-$setting.toml" --runs-dir "$runs" | run_dir_of)
        secs[$kind-$setting]=$(took "$t0" "$(now)")
    done
}
train 1v1
train 4v1
# The 1-D scenario: self-play only (its phase 2 is the paper's Fig. 7: a pursuer that learned to
# capture an evader that reaches a fixed position).
t0=$(now)
dir[sp-1d]=$("$orch" up scenarios/self-play-1d.toml --runs-dir "$runs" | run_dir_of)
secs[sp-1d]=$(took "$t0" "$(now)")

# Whether either side improved from phase to phase: each self-play run's cross-play table (six
# snapshots of each side spread from its first to its last, 10 episodes per pair; `orchestrator
# crossplay`).
declare -A crossplay
t0=$(now)
for setting in 1v1 4v1 1d; do
    "$orch" crossplay "${dir[sp-$setting]}" --spread 6 --episodes 10 > /dev/null
    crossplay[$setting]=$(sed '1d; /^Regenerate: /d' "${dir[sp-$setting]}/crossplay/crossplay.md")
    cp "${dir[sp-$setting]}/crossplay/crossplay.png" "$plots/crossplay-$setting.png"
done
crossplay_s=$(took "$t0" "$(now)")

# --- Evaluation -----------------------------------------------------------------------------
# One protocol for every cell: capture within 0.2 m held 5 s, a 20 s limit (the paper's hold and
# limit; its 3 cm radius cannot be held by two airframes that touch at 0.12 m), the floor ends an
# episode, the self-play scenario's arena, teams and spawn boxes, 5 trials x 20 episodes,
# exploration off.
# scenario_value SETTING KEY: KEY's value in the setting's self-play scenario (0.0 if absent).
scenario_value() { awk -v k="$2" '$1 == k && $2 == "=" { v = $3 } END { print (v == "" ? "0.0" : v) }' "scenarios/self-play-$1.toml"; }
# goal_dwell SETTING: the seconds the setting's self-play evader must stay in its goal.
goal_dwell() { sed -n 's/^goal = .*dwell_s = \([0-9.]*\).*/\1/p' "scenarios/self-play-$1.toml"; }
# eval_scenario SETTING NAME PURSUER EVADER: PURSUER is pure-pursuit | module | boids-pe:<weights>
# (through the scenario's module) | no-module:<weights>; EVADER is linear | random | self-play |
# actor:<weights> (an actor with no target of its own).
eval_scenario() {
    local setting=$1 name=$2 pursuer=$3 evader=$4 sp=scenarios/self-play-$1.toml
    local pw=1.0 aw=0.0 bw=0.0 pbrain pweights="" ebrain eweights="" target="" record=false unit="" brake=""
    case $pursuer in
        pure-pursuit) pbrain=pure-pursuit ;;
        module) pbrain=hover pw=0.0 aw=$(scenario_value "$setting" apollonius_weight) bw=$(scenario_value "$setting" boids_weight) ;;
        boids-pe:*)
            pbrain=actor pweights="weights = \"${pursuer#boids-pe:}\""
            pw=$(scenario_value "$setting" policy_weight) aw=$(scenario_value "$setting" apollonius_weight) bw=$(scenario_value "$setting" boids_weight)
            ;;
        no-module:*) pbrain=actor pweights="weights = \"${pursuer#no-module:}\"" unit=$alone_unit brake=$alone_brake ;;
    esac
    case $evader in
        linear | random) ebrain=$evader ;;
        self-play)
            ebrain=actor eweights="weights = \"${dir[sp-$setting]}/pool/evader.weights\""
            # Its own goal stays: reaching the safe area ends the episode uncaptured.
            target=$(sed -n 's/^safe_area = \(.*\)/evader_target = \1/p' "$sp")
            ;;
        actor:*) ebrain=actor eweights="weights = \"${evader#actor:}\"" ;;
    esac
    [[ $name == table6-*-self-play || $name == fig* ]] && record=true
    cat << EOF
name = "$name"
seed = 2024

[episode]
capture_radius = 0.2
hold_s = 5.0
max_s = 20.0
end_on_collision = ["floor"]
$target

[arena]
$(sed -n '/^axes = /p' "$sp")

[run]
episodes = 20
record = $record

[controller]
policy_weight = $pw
boids_weight = $bw
apollonius_weight = $aw
$brake

[learner]
$(grep '^hidden = ' "$sp")
$unit

[[team]]
role = "pursuer"
brain = "$pbrain"
$pweights
$(awk '/^role = "pursuer"/ { p = 1 } /^role = "evader"/ { p = 0 } p && /^(count|max_speed|initial_speed|spawn_min|spawn_max) =/' "$sp")

[[team]]
role = "evader"
brain = "$ebrain"
$eweights
$(awk '/^role = "evader"/ { e = 1 } e && /^(max_speed|initial_speed|spawn_min|spawn_max) =/' "$sp")
EOF
}
# eval_file NAME TRIALS [EVAL_ARGS...]: evaluates $runs/NAME.toml over TRIALS trials of 20 episodes
# (`orchestrator eval` with EVAL_ARGS) and prints the evaluation's run directory.
eval_file() {
    local name=$1 trials=$2
    shift 2
    "$orch" eval "$runs/$name.toml" --runs-dir "$runs" --trials "$trials" "$@" | run_dir_of
}
# eval_run SETTING NAME PURSUER EVADER [TRIALS]: evaluates that cell over TRIALS (5) trials of 20
# episodes and prints the evaluation's run directory.
eval_run() {
    eval_scenario "$1" "$2" "$3" "$4" > "$runs/$2.toml"
    eval_file "$2" "${5:-5}"
}
# per_trial RUN_DIR: its evaluation's captures per trial, as "a, b, c, d, e (min~max)".
per_trial() {
    awk -F, 'NR > 1 { n = $3 + 0; c[NR - 1] = n; if (NR == 2 || n < min) min = n; if (NR == 2 || n > max) max = n }
        END { s = c[1]; for (i = 2; i in c; i++) s = s ", " c[i]; printf "%s (%d~%d)", s, min, max }' "$1/eval.csv"
}
# evaluate SETTING NAME PURSUER EVADER: prints "a, b, c, d, e (min~max)", the captures per trial,
# and keeps the plots of the first episode of a recorded evaluation.
evaluate() {
    local out f
    out=$(eval_run "$@")
    for f in "$out"/trial-1/plots/arena0-episode0*.png; do
        if [ -e "$f" ]; then cp "$f" "$plots/$2-$(basename "$f")"; fi
    done
    per_trial "$out"
}
declare -A cell
t0=$(now)
for evader in linear random self-play; do
    cell[sp-$evader]=$(evaluate 1v1 "table-sp-$evader" "boids-pe:${dir[sp-1v1]}/pool/pursuer.weights" "$evader")
    cell[nsp-$evader]=$(evaluate 1v1 "table-nsp-$evader" "boids-pe:${dir[no-self-play-1v1]}/pursuer.weights" "$evader")
done
tables_s=$(took "$t0" "$(now)")
# Self-play against none, beyond the tables' noise: the same two 1v1 pursuers against the random
# and the self-play-trained evader over 25 trials x 20 episodes (the first five trials are the
# tables'; both pursuers meet the same initial states).
# captures_of_500 SETTING NAME PURSUER EVADER: the captures of 25 trials x 20 episodes.
captures_of_500() {
    local out
    out=$(eval_run "$@" 25)
    awk -F, 'NR > 1 { s += $3 } END { print s }' "$out/eval.csv"
}
declare -A of500
t0=$(now)
for evader in random self-play; do
    of500[sp-$evader]=$(captures_of_500 1v1 "compare-sp-$evader" "boids-pe:${dir[sp-1v1]}/pool/pursuer.weights" "$evader")
    of500[nsp-$evader]=$(captures_of_500 1v1 "compare-nsp-$evader" "boids-pe:${dir[no-self-play-1v1]}/pursuer.weights" "$evader")
done
compare_s=$(took "$t0" "$(now)")
# compare_row EVADER LABEL: a row of the comparison, with one standard deviation of the difference
# of two binomial counts of 500, sqrt(500 p1 (1 - p1) + 500 p2 (1 - p2)).
compare_row() {
    awk -v a="${of500[sp-$1]}" -v b="${of500[nsp-$1]}" -v label="$2" 'BEGIN {
        p = a / 500; q = b / 500; sd = sqrt(500 * p * (1 - p) + 500 * q * (1 - q))
        printf "| %s | %d | %d | %+d | %.1f |\n", label, a, b, a - b, sd }'
}
# Table 5's bound: the episodes of its seeds in which a pursuer flying straight at full speed could
# hold the capture before an evader that flies straight to the safe area arrives
# (scripts/capture-bound.py --straight-to-target; numpy from .venv).
./scripts/setup.sh
target=$(sed -n 's/^safe_area = \(.*\)/evader_target = \1/p' scenarios/self-play-1v1.toml)
eval_scenario 1v1 table5-bound pure-pursuit linear | sed "s/^end_on_collision = .*/&\n$target/" > "$runs/table5-bound.toml"
# bound_of NAME [ARGS...]: how many of $runs/NAME.toml's episodes capture-bound.py allows.
bound_of() {
    local name=$1
    shift
    .venv/bin/python scripts/capture-bound.py "$runs/$name.toml" "$@" | sed -n 's/.*episodes, \([0-9]*\) within reach.*/\1/p'
}
table5_bound=$(bound_of table5-bound --straight-to-target)
# What 1v1 self-play's first capture phase meets: the module alone (no learned action) against
# the pool's phase-1 evader, under that phase's rules (the self-play scenario's hold and time limit,
# the safe area ending an episode): how its episodes end, and how many of them end with the evader's
# own crash (UAV 1 among those that touched something).
eval_scenario 1v1 phase2-module module "actor:${dir[sp-1v1]}/pool/1-evader-to-goal-evader.weights" |
    sed -e "s/^hold_s = .*/hold_s = $(scenario_value 1v1 hold_s)/" -e "s/^max_s = .*/max_s = $(scenario_value 1v1 max_s)/" \
        -e "s/^end_on_collision = .*/&\n$target/" > "$runs/phase2-module.toml"
phase2_module=$(eval_file phase2-module 5)
phase2_outcomes=$(cat "$phase2_module"/trial-*/episodes.csv | awk -F, '$1 != "arena" { o[$3]++; if ($3 == "crash" && $13 ~ /(^|;)1(;|$)/) e++ }
    END { printf "%d captures, %d timeouts, %d crashes (%d of them the evader'"'"'s), %d reached the safe area", o["capture"], o["timeout"], o["crash"], e, o["reached"] }')
# Table 4's ceiling: the random evader does not react to the pursuer (its seeded headings depend on
# its own position alone), so capture-bound.py bounds its seeds too; and the module alone against
# it, flown, flown with the downwash off, and kinematically (every UAV at its commanded velocity),
# to tell the strategy's misses from the airframes'.
eval_scenario 1v1 table4-bound pure-pursuit random > "$runs/table4-bound.toml"
table4_bound=$(bound_of table4-bound)
t0=$(now)
cell[module-random]=$(evaluate 1v1 table4-module module random)
eval_scenario 1v1 table4-module-no-downwash module random | sed 's/^\[arena\]$/[physics]\ndownwash = "off"\n\n&/' > "$runs/table4-module-no-downwash.toml"
cell[module-random-no-downwash]=$(per_trial "$(eval_file table4-module-no-downwash 5)")
eval_scenario 1v1 table4-module-kinematic module random > "$runs/table4-module-kinematic.toml"
cell[module-random-kinematic]=$(per_trial "$(eval_file table4-module-kinematic 5 --flight kinematic)")
table4_ceiling_s=$(took "$t0" "$(now)")
t0=$(now)
for setting in 1v1 4v1; do
    cell[pp-$setting]=$(evaluate "$setting" "table6-$setting-pure-pursuit" pure-pursuit linear)
    cell[module-$setting]=$(evaluate "$setting" "table6-$setting-module" module linear)
    cell[nomod-$setting]=$(evaluate "$setting" "table6-$setting-no-module" "no-module:${dir[no-module-$setting]}/pursuer.weights" linear)
    cell[boidspe-$setting]=$(evaluate "$setting" "table6-$setting-boids-pe" "boids-pe:${dir[no-self-play-$setting]}/pursuer.weights" linear)
    cell[selfplay-$setting]=$(evaluate "$setting" "table6-$setting-self-play" "boids-pe:${dir[sp-$setting]}/pool/pursuer.weights" linear)
done
table6_s=$(took "$t0" "$(now)")
t0=$(now)
pool_1d=${dir[sp-1d]}/pool
cell[fig7]=$(evaluate 1d fig7-1d-without-self-play "boids-pe:$pool_1d/2-pursuer-capture-pursuer.weights" "actor:$pool_1d/1-evader-to-goal-evader.weights")
cell[fig8]=$(evaluate 1d fig8-1d-self-play "boids-pe:$pool_1d/pursuer.weights" self-play)
fig_s=$(took "$t0" "$(now)")
# phases_table SETTING: the self-play run's phases.csv as a markdown table.
phases_table() {
    local csv=${dir[sp-$1]}/phases.csv
    sed -n '1 { s/,/ | /g; s/^/| /; s/$/ |/; p }' "$csv"
    head -1 "$csv" | awk -F, '{ s = "|"; for (i = 1; i <= NF; i++) s = s "---|"; print s }'
    sed -n '2,$ { s/,/ | /g; s/^/| /; s/$/ |/; p }' "$csv"
}

{
    echo "# Reproduction of the paper's Tables 3–6"
    echo
    echo "Written by \`scripts/reproduce.sh\` at commit $commit on $(nproc) cores"
    echo "($(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | sed 's/^ //')), $(took "$began_all" "$(date +%s)") s in all. Every number below comes"
    echo "from runs that script made; the paper's published figures stand beside them, marked as such."
    echo
    echo "## Protocol and deviations"
    echo
    echo "- Every cell: 5 trials × 20 episodes (\`orchestrator eval\`), learning and exploration off, trial k"
    echo "  seeded derive_seed(2024, k). A capture: a pursuer within **0.2 m** of the evader held **5 s**, within"
    echo "  **20 s**. The paper's 3 cm cannot be held by two cf2x airframes, which touch at 0.12 m centre to"
    echo "  centre. The floor ends an episode as a crash; walls do not."
    echo "- Arena 6 × 6 × 3 m. 1v1: the pursuer starts in the south-east corner region, the evader in the"
    echo "  middle (\`scenarios/self-play-1v1.toml\`); 4v1: four pursuers anywhere, the evader in the middle"
    echo "  (\`scenarios/self-play-4v1.toml\`). Every UAV flies 0.5 m/s at full action."
    echo "- Pursuers learned with DDPG (hidden [64, 64], this repository's defaults otherwise) on the velocity"
    echo "  action, through the bio-inspired module (command = 0.3 × action + Apollonius steering, + Boids in"
    echo "  4v1) except in the rows \"without the module\". Not in the paper: within 2.5 capture radii (0.5 m) of"
    echo "  the evader the action's weight falls linearly to 0 at the radius, where the striker holds alone"
    echo "  (\`[controller] policy_handover_m\`, \`docs/controller.md\`). The paper gives no reward constants; ours"
    echo "  are in the scenario files."
    echo "- **Self-play**: the phase machine of the paper's Fig. 6, a gate of 3 successes in the last 6"
    echo "  episodes, a budget of $(budget 1v1) steps in 1v1, $(budget 4v1) in 4v1 (1v1: ${secs[sp-1v1]} s, 4v1: ${secs[sp-4v1]} s); its phases are below. Its"
    echo "  training rules differ from the evaluation's: capture held $(scenario_value 1v1 hold_s) s (a 5 s hold gives the learners too"
    echo "  few successes to gate on), episodes of $(scenario_value 1v1 max_s) s in 1v1, $(scenario_value 4v1 max_s) s in 4v1. In the first phase the"
    echo "  evader learns to reach its goal and stay there (the paper's \"achieve and maintain\"), $(goal_dwell 1v1) s in 1v1 and 4v1,"
    echo "  while the pursuers hold still."
    echo "- **Without self-play** (1v1: ${secs[no-self-play-1v1]} s, 4v1: ${secs[no-self-play-4v1]} s): the same scenario, networks and"
    echo "  rules, the pursuers learning in as many episodes as the self-play run played (1v1: ${episodes[1v1]}, 4v1:"
    echo "  ${episodes[4v1]}) against the linear evader. **DDPG without the module**: the actor alone, trained"
    echo "  as the pursuer alone of \`docs/results/learning.md\`'s task B: on the evaluation's rules (5 s hold"
    echo "  within 20 s), paid the hold's progress (\`[reward] hold_gain = 60\`), flying under the controller's"
    echo "  face brake (\`[controller] face_brake_s = 0.6\`, a velocity cap near a face that does no pursuit; in its"
    echo "  evaluation too), the evader's relative position in 2 cm units (4v1: the teammates' in metres,"
    echo "  \`[learner] teammate_unit_m\`); 1v1: ${alone_episodes[1v1]} episodes, ${secs[no-module-1v1]} s;"
    echo "  4v1: ${alone_episodes[4v1]} episodes (about its self-play run's steps), ${secs[no-module-4v1]} s."
    echo "- **The self-play-trained evader** is the pool's last evader (\`pool/evader.weights\`); reaching its"
    echo "  safe area ends an episode uncaptured."
    echo "- **1-D** (\`scenarios/self-play-1d.toml\`, ${secs[sp-1d]} s, $(budget 1d) steps): both UAVs move along x only (rapier"
    echo "  locks y and z), the pursuer at 0.8 m/s behind a 0.5 m/s evader; goal 1 m ahead, safe area at the far"
    echo "  end. Same gate and module as 1v1, episodes of $(scenario_value 1d max_s) s, the goal kept $(goal_dwell 1d) s."
    echo "- Not reproduced: the paper's four published baselines (PSO-M3DDPG, DualCL, RL-CombatA3C, batA3C: no"
    echo "  code to rerun)."
    echo
    for setting in 1v1 4v1 1d; do
        echo "Self-play's phases, $setting (\`phases.csv\`):"
        echo
        phases_table "$setting"
        echo
    done
    echo "## Cross-play: did self-play improve either side?"
    echo
    echo "Six snapshots of each side of each self-play run, spread evenly from its first to its last, every"
    echo "pursuer against every evader (\`orchestrator crossplay RUN_DIR --spread 6 --episodes 10\`, each run's training rules: capture held"
    echo "$(scenario_value 1v1 hold_s) s, within $(scenario_value 1v1 max_s) s in 1v1, $(scenario_value 4v1 max_s) s in 4v1 and $(scenario_value 1d max_s) s in 1-D), $crossplay_s s in all. A self-play run that works shows later pursuers beating earlier"
    echo "evaders and the other way round."
    echo
    for setting in 1v1 4v1 1d; do
        echo "### $setting"
        echo "${crossplay[$setting]}"
        echo
        echo "![cross-play $setting](results/plots/crossplay-$setting.png)"
        echo
    done
    echo "## Tables 3–5: pursuers trained with and without self-play (1v1)"
    echo
    echo "Evaluation: $tables_s s for the three tables."
    echo
    echo "| Table | evader | trained with self-play (ours) | trained without self-play (ours) | with self-play (paper) | without self-play (paper) |"
    echo "|---|---|---|---|---|---|"
    echo "| 3 | uniform linear motion | ${cell[sp-linear]} | ${cell[nsp-linear]} | 20, 19, 20, 20, 20 (19~20) | 16, 17, 18, 16, 14, 17 (14~18) |"
    echo "| 4 | random motion | ${cell[sp-random]} | ${cell[nsp-random]} | 16, 15, 15, 17, 16 (15~17) | 9, 10, 11, 8, 9 (8~11) |"
    echo "| 5 | the self-play-trained evader | ${cell[sp-self-play]} | ${cell[nsp-self-play]} | 7, 8, 8, 6, 9 (6~9) | 3, 4, 5, 3, 3 (3~5) |"
    echo
    echo "(The paper's Table 3 lists six figures for five trials.)"
    echo
    echo "Table 4's ceiling ($table4_ceiling_s s). The random evader does not react to the pursuer, so its paths are"
    echo "known in advance: a pursuer flying straight at 0.5 m/s from its first tick could hold 0.2 m for"
    echo "5 s in $table4_bound of Table 4's 100 episodes (\`scripts/capture-bound.py\` on its seeds). The module alone"
    echo "(no learned action) against it, on the same seeds:"
    echo
    echo "| the module alone against the random evader | captures per trial of 20 |"
    echo "|---|---|"
    echo "| flown (as the tables) | ${cell[module-random]} |"
    echo "| flown, downwash off (\`[physics] downwash = \"off\"\`) | ${cell[module-random-no-downwash]} |"
    echo "| kinematic (\`orchestrator eval --flight kinematic\`: every UAV at its commanded velocity) | ${cell[module-random-kinematic]} |"
    echo
    echo "What the kinematic row captures and the flown one misses is the airframes': the evader turns every"
    echo "second at the pursuer's own top speed, and the striker, level beside it at 0.16 m of the 0.2 m"
    echo "radius, has no speed to spare to make up a gap a turn opens. It reads the evader's command from the"
    echo "evader's attitude, which shows a turn before the velocity does (\`docs/controller.md\`); when it still"
    echo "slides below a climbing evader, the evader's wake presses it down (the downwash-off row: how much of"
    echo "it that is). Table 4's pursuers fly a learned 0.3 × action over this module, which gives way to"
    echo "the striker within 0.5 m."
    echo
    echo "Self-play's first capture phase (1v1, phase 2 above) meets the evader of phase 1, which learned to"
    echo "reach its goal and stay there $(goal_dwell 1v1) s; phase 2's episodes end only at the safe area. The module alone (no"
    echo "learned action) against it, under phase 2's rules (capture held $(scenario_value 1v1 hold_s) s within $(scenario_value 1v1 max_s) s), 5 × 20 episodes:"
    echo "$phase2_outcomes. An evader that crashes ends the episode uncaptured."
    echo
    echo "Table 5's bound: against an evader that flies straight to the safe area at its full speed, a pursuer"
    echo "flying straight at its own (0.5 m/s) could hold 0.2 m for 5 s before the evader arrives in"
    echo "$table5_bound of Table 5's 100 episodes (\`scripts/capture-bound.py --straight-to-target\` on Table 5's"
    echo "seeds and spawn boxes): the spawn boxes put the evader nearer the safe area than the pursuer, so"
    echo "a self-play evader that learned its task leaves nothing to capture."
    echo
    echo "## Self-play against none, 500 episodes each"
    echo
    echo "The same two 1v1 pursuers as Tables 4 and 5, 25 trials × 20 episodes each (trial k seeded"
    echo "derive_seed(2024, k); the first five are the tables'), both meeting the same initial states;"
    echo "$compare_s s. A difference counts once it is well beyond one standard deviation of the difference of"
    echo "two binomial counts (the last column)."
    echo
    echo "| evader | with self-play, captures of 500 | without self-play | difference | one sd of the difference |"
    echo "|---|---:|---:|---:|---:|"
    compare_row random "random motion (Table 4)"
    compare_row self-play "the self-play-trained evader (Table 5)"
    echo
    echo "## Table 6: captures per trial of 20 against the linear evader"
    echo
    echo "Evaluation: $table6_s s."
    echo
    echo "| scenario | model | trials 1–5 (ours) | trials 1–5 (paper, published) |"
    echo "|---|---|---|---|"
    for setting in 1v1 4v1; do
        echo "| $setting | pure pursuit | ${cell[pp-$setting]} | – |"
        echo "| $setting | scripted Boids + Apollonius (the module alone) | ${cell[module-$setting]} | – |"
        echo "| $setting | DDPG without the module | ${cell[nomod-$setting]} | – |"
        if [ "$setting" = 1v1 ]; then paper_boidspe="18, 15, 17, 17, 16"; else paper_boidspe="19, 18, 19, 17, 20"; fi
        echo "| $setting | Boids-PE: DDPG + the module, no self-play | ${cell[boidspe-$setting]} | $paper_boidspe (Boids-PE) |"
        echo "| $setting | Boids-PE + self-play | ${cell[selfplay-$setting]} | – |"
    done
    echo "| 1v1 | PSO-M3DDPG | not rerun | 12, 14, 14, 12, 15 |"
    echo "| 1v1 | DualCL | not rerun | 10, 11, 10, 8, 12 |"
    echo "| 1v1 | RL-CombatA3C | not rerun | 15, 15, 16, 14, 15 |"
    echo "| 4v1 | PSO-M3DDPG | not rerun | 16, 16, 14, 15, 15 |"
    echo "| 4v1 | DualCL | not rerun | 12, 11, 13, 12, 14 |"
    echo "| 4v1 | RL-CombatA3C | not rerun | 18, 19, 18, 17, 17 |"
    echo
    echo "The paper's Table 6 does not say whether its Boids-PE rows were trained with self-play, nor which"
    echo "evader they face; its text extraction garbles the continued part: the 4v1 RL-CombatA3C and Boids-PE"
    echo "rows are read from it as printed above, and its batA3C rows are unreadable (its text gives averages"
    echo "of 13 captures in both settings)."
    echo
    echo "## The 1-D scenario (the paper's Figs. 7–8)"
    echo
    echo "Evaluation: $fig_s s, the protocol above on the 1-D line."
    echo
    echo "| figure | pursuer | evader | captures per trial of 20 (ours) |"
    echo "|---|---|---|---|"
    echo "| 7 | the pursuer of phase 2 (it learned against the evader that reaches a fixed position) | the evader of phase 1 (it learned to reach the goal), no target | ${cell[fig7]} |"
    echo "| 8 | self-play's last pursuer | self-play's last evader, its safe area ending an episode | ${cell[fig8]} |"
    echo
    echo "The paper gives these as trajectories only. The first episode of each, x, y, z against time (y and"
    echo "z stay put) and a top view:"
    echo
    for f in "$plots"/fig*-arena0-episode0*.png; do
        if [ -e "$f" ]; then echo "![$(basename "$f" .png)](results/plots/$(basename "$f"))"; fi
    done
    echo
    echo "## Trajectories"
    echo
    echo "The first episode of each Boids-PE + self-play evaluation against the linear evader, x, y, z"
    echo "against time and a top view (1v1 in 3-D as the paper's Figs. 9–10, 4v1 as its Figs. 11–12):"
    echo
    for f in "$plots"/table6-*-self-play-arena0-episode0*.png; do
        if [ -e "$f" ]; then echo "![$(basename "$f" .png)](results/plots/$(basename "$f"))"; fi
    done
    echo
    echo "Regenerate: \`scripts/reproduce.sh\`."
} > "$out"
echo "wrote $out"
