#!/usr/bin/env bash
# The learning results, docs/results/learning.md (the learning issue's tasks):
# - A: a pursuer learns alone (no module) against the slow linear evader
#   (scenarios/train-1v1-slow-no-module.toml), with DDPG, TD3 and SAC at the [learner] defaults,
#   beside pure pursuit in the same setting;
# - B: alone in the paper's 1v1 linear task (train-1v1-linear-no-module.toml), DDPG, TD3 and SAC;
# - C: over the Boids/Apollonius module (train-1v1-linear.toml), DDPG, against the module alone;
# - the Python learner of examples/python-learner beside pure pursuit in its setting.
# Every arm of a task is evaluated with the paper's protocol (trials of 20 episodes, learning and
# exploration off) on the same seeds: `orchestrator eval` of the trained weights with the
# training scenario's seed. Also each run's learning curve, wall time, updates per transition and
# updates/s, and the actor's mean |a| and saturated share over training (learning.csv).
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build --release --workspace --bins
# numpy for scripts/capture-bound.py and the Python learner, in .venv.
./scripts/setup.sh > /dev/null
orch=./target/release/orchestrator
out=docs/results
runs=$(mktemp -d)
trap 'if [ $? = 0 ]; then rm -rf "$runs"; else echo "runs kept in $runs" >&2; fi' EXIT
mkdir -p "$out/plots"
run_dir_of() { sed -n 's/^run: //p' | tail -1; }
captures() { awk -F, 'NR > 1 { s += $3 } END { print s + 0 }' "$1"; }
now() { date +%s.%N; }
took() { awk -v a="$1" -v b="$2" 'BEGIN { printf "%.0f", b - a }'; }
# frozen SCENARIO WEIGHTS OUT: SCENARIO's learning pursuer flown frozen with WEIGHTS.
frozen() {
    sed "s|^brain = \"actor\"|brain = \"actor\"\nweights = \"$2\"\nlearn = false|" "$1" > "$3"
}
# scripted SCENARIO BRAIN OUT: SCENARIO with its learning pursuer replaced by BRAIN.
scripted() {
    sed "s|^brain = \"actor\"|brain = \"$2\"|; /^command = /d" "$1" > "$3"
}
# stats RUN_DIR: updates per transition, mean |a| and saturated share over the publications
# that had trained.
stats() {
    awk -F, 'NR > 1 && $7 != "" { n++; a += $7; s += $8; u = $3; t = $4 }
        END { if (n) printf "%.2f | %.2f | %.2f", u / t, a / n, s / n; else printf "– | – | –" }' "$1/learning.csv"
}
# train SCENARIO NAME: trains (and evaluates 5 x 20), copies its curve, keeps when the training
# capture rate first reached 95% in $runs/NAME.reached, prints "dir wall_s".
train() {
    local began ended log
    began=$(now)
    log=$($orch up "$1" --runs-dir "$runs")
    ended=$(now)
    echo "$log" | sed -n 's/^95% capture rate over [^:]*: //p' > "$runs/$2.reached"
    cp "$(echo "$log" | run_dir_of)/learning-curve.png" "$out/plots/$2-curve.png"
    echo "$(echo "$log" | run_dir_of) $(took "$began" "$ended")"
}
# bound SCENARIO TRIALS: the episodes of TRIALS x 20 that a pursuer flying straight at full speed
# could capture (scripts/capture-bound.py).
bound() {
    .venv/bin/python scripts/capture-bound.py "$1" --trials "$2" | sed -n 's/.*episodes, \([0-9]*\) within reach.*/\1/p'
}
# evaluate SCENARIO TRIALS: captures of TRIALS x 20.
evaluate() {
    captures "$($orch eval "$1" --trials "$2" --episodes 20 --runs-dir "$runs" | run_dir_of)/eval.csv"
}
# learned_row LABEL DIR CAPTURES OF NAME: a learned arm's row (NAME as given to train).
learned_row() {
    local dir=$2 updates train_s
    updates=$(tail -n 1 "$dir/learning.csv" | cut -d, -f3)
    train_s=$(awk -F, 'END { print $3 }' "$dir/curve.csv")
    echo "| $1 | $3 of $4 | $(awk -F, 'END { print $1 }' "$dir/curve.csv") | $train_s | $(cat "$runs/$5.reached") | $(awk -v u="$updates" -v s="$train_s" 'BEGIN { printf "%.0f", u / s }') | $(stats "$dir") |"
}

{
    echo "# Learning results"
    echo
    echo "Written by \`scripts/learning-results.sh\` at commit $(git rev-parse --short HEAD) on"
    echo "$(nproc) cores ($(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | sed 's/^ //')), in $(date -u +%Y-%m-%d)."
    echo "Training runs are deterministic (same commit, same weights); wall times are this machine's."
    echo "Every arm of a task is evaluated on the same seeds (the training scenario's), learning and"
    echo "exploration off. 5 × 20 episodes give a count of 100; its noise at p = 0.9 is about ±6 (one"
    echo "standard deviation, ±3 at p = 0.97)."
    echo
    echo "Learned actors fly the Cartesian velocity action (\`[learner] action = \"velocity\"\`: a ∈ [−1, 1]³,"
    echo "max_speed · a capped at max_speed), not the paper's [v_x, v_y, v_z, v_m]; each decision is held"
    echo "\`action_repeat\` ticks. Both are deviations from the paper (scenarios/README.md says why)."
    echo
    echo "Columns of the learned rows: evaluated captures; training episodes; training wall time (s);"
    echo "when the training capture rate over 20 episodes (exploration on) first reached 95%;"
    echo "updates/s over the training; updates per transition; the actor's mean |a| and share of"
    echo "|a| > 0.99 on the replayed observations, averaged over the run's publications."
} > "$runs/head.md"

# --- Task A ---------------------------------------------------------------------------------
task_a=scenarios/train-1v1-slow-no-module.toml
{
    echo
    echo "## A. Alone against the slow linear evader"
    echo
    echo "\`$task_a\`: evader 0.25 m/s, pursuer 0.5 m/s, capture 0.2 m held 0.5 s, 10 s limit, 8 arenas,"
    echo "400 training episodes, \`[learner]\` at the defaults but for the algorithm."
    echo
    echo "| pursuer | captures | episodes | wall s | 95% training rate | updates/s | updates per transition | mean \\|a\\| | saturated |"
    echo "|---|---:|---:|---:|---|---:|---:|---:|---:|"
} > "$runs/a.md"
for algorithm in ddpg td3 sac; do
    scenario=$runs/task-a-$algorithm.toml
    sed "s/^algorithm = \"ddpg\"/algorithm = \"$algorithm\"/" "$task_a" > "$scenario"
    read -r dir _ < <(train "$scenario" "task-a-$algorithm")
    learned_row "learned, $algorithm" "$dir" "$(captures "$dir/eval/eval.csv")" 100 "task-a-$algorithm" >> "$runs/a.md"
done
scripted "$task_a" pure-pursuit "$runs/task-a-pure-pursuit.toml"
echo "| scripted: pure pursuit | $(evaluate "$runs/task-a-pure-pursuit.toml" 5) of 100 | – | – | – | – | – | – | – |" >> "$runs/a.md"
echo "| bound: straight at full speed from the first tick (\`scripts/capture-bound.py\`) | $(bound "$task_a" 5) of 100 | – | – | – | – | – | – | – |" >> "$runs/a.md"
{
    echo
    for algorithm in ddpg td3 sac; do
        echo "![task A, $algorithm](plots/task-a-$algorithm-curve.png)"
    done
} >> "$runs/a.md"

# --- Task A by the observation's unit of relative position -------------------------------------
{
    echo
    echo "### A, by the unit of the observation's relative positions"
    echo
    echo "The same task with \`[learner] relative_unit_m\` (the metres of another UAV's relative position"
    echo "that read as 1) at 1 (metres, the default) and 0.1 beside the scenario's 0.02 of the table above. In metres the"
    echo "learned pursuers stop short of the evader, outside its capture radius (0.2 m), and seldom capture."
    echo
    echo "| pursuer | captures | episodes | wall s | 95% training rate | updates/s | updates per transition | mean \\|a\\| | saturated |"
    echo "|---|---:|---:|---:|---|---:|---:|---:|---:|"
} >> "$runs/a.md"
for unit in 1.0 0.1; do
    for algorithm in ddpg td3; do
        name=task-a-$algorithm-unit-$unit
        sed "s/^algorithm = \"ddpg\"/algorithm = \"$algorithm\"/; s/^relative_unit_m = .*/relative_unit_m = $unit/" "$task_a" > "$runs/$name.toml"
        read -r dir _ < <(train "$runs/$name.toml" "$name")
        learned_row "learned, $algorithm, relative_unit_m = $unit" "$dir" "$(captures "$dir/eval/eval.csv")" 100 "$name" >> "$runs/a.md"
        rm -f "$out/plots/$name-curve.png"
    done
done

# --- Tasks B and C ----------------------------------------------------------------------------
{
    echo
    echo "## B and C. The paper's 1v1 linear task, alone and over the module"
    echo
    echo "Evader ≤ 0.5 m/s in uniform linear motion, capture 0.2 m held 5 s, 20 s limit, 16 arenas,"
    echo "DDPG unless a row names another algorithm; $(sed -n 's/^episodes = //p' scenarios/train-1v1-linear-no-module.toml) training episodes alone, $(sed -n 's/^episodes = //p' scenarios/train-1v1-linear.toml) over the module (the rows marked \"320 episodes\""
    echo "train the pursuer alone for as long). The module alone and pure pursuit are evaluated with the training"
    echo "scenario's seed (11), so on the same evaluation seeds as the learned actors. Alone, the"
    echo "scenario pays the capture hold's progress (\`hold_gain = 60\`); over the module, Eq. 3's"
    echo "near reward is the default 0.1 per tick. The rows marked \"before\" train with the reward both"
    echo "had until then, 1 per tick near the evader and no \`hold_gain\`: a stream worth more than the"
    echo "capture (\`docs/learning.md\`). Over the module the pursuer flies under the controller's face"
    echo "brake (\`[controller] face_brake_s = 0.6\`, \`docs/controller.md\`), and so does the pursuer"
    echo "alone, a velocity cap near a face that does no pursuit; the rows marked \`face_brake_s = 0\`"
    echo "fly without it. The module's striker meets the evader's course at the evader's commanded"
    echo "speed (\`course_speed = \"commanded\"\`, \`docs/controller.md\`)."
    echo
    echo "| pursuer | captures | episodes | wall s | 95% training rate | updates/s | updates per transition | mean \\|a\\| | saturated |"
    echo "|---|---:|---:|---:|---|---:|---:|---:|---:|"
} > "$runs/bc.md"
# bc_arm SCENARIO NAME LABEL: trains SCENARIO (as NAME for train) and adds its row, evaluated
# 25 x 20 with its weights frozen, to the table of B and C.
bc_arm() {
    local dir
    read -r dir _ < <(train "$1" "$2")
    frozen "$1" "$dir/pursuer.weights" "$runs/$2-frozen.toml"
    learned_row "$3" "$dir" "$(evaluate "$runs/$2-frozen.toml" 25)" 500 "$2" >> "$runs/bc.md"
}
# variant SCENARIO NAME SED: SCENARIO edited by the sed script SED into $runs/NAME.toml; an edit
# that changes nothing (the scenario no longer has the line) stops the script.
variant() {
    sed "$3" "$1" > "$runs/$2.toml"
    if cmp -s "$1" "$runs/$2.toml"; then
        echo "variant $2: '$3' changes nothing in $1" >&2
        exit 1
    fi
}
# variant_arm SCENARIO NAME LABEL SED: bc_arm of the variant NAME of SCENARIO (its learning curve
# is not kept).
variant_arm() {
    variant "$1" "$2" "$4"
    bc_arm "$runs/$2.toml" "$2" "$3"
    rm -f "$out/plots/$2-curve.png"
}
for name in train-1v1-linear-no-module train-1v1-linear; do
    bc_arm "scenarios/$name.toml" "$name" "learned: \`$name\`"
done
variant_arm scenarios/train-1v1-linear-no-module.toml b-td3 "learned: \`train-1v1-linear-no-module\`, TD3" \
    's/^algorithm = "ddpg"/algorithm = "td3"/'
variant_arm scenarios/train-1v1-linear-no-module.toml b-sac "learned: \`train-1v1-linear-no-module\`, SAC" \
    's/^algorithm = "ddpg"/algorithm = "sac"/'
variant_arm scenarios/train-1v1-linear-no-module.toml b-unbraked \
    "learned: \`train-1v1-linear-no-module\`, face_brake_s = 0" 's/^face_brake_s = .*/face_brake_s = 0.0/'
# Alone for 320 episodes, as long as over the module and as the "before" row below.
variant_arm scenarios/train-1v1-linear-no-module.toml b-320 \
    "learned: \`train-1v1-linear-no-module\`, 320 episodes" 's/^episodes = .*/episodes = 320/'
# Both scenarios with the reward they had before, for 320 episodes: near_reward 1 per tick, a
# stream worth more than a capture, and no hold_gain. The scenario check refuses it for the
# built-in learner, so the learner binary runs as a replacement (`[learner] command`), which the
# check leaves alone.
for name in train-1v1-linear-no-module train-1v1-linear; do
    sed "/^hold_gain = /d; s/^episodes = .*/episodes = 320/; s|^\[learner\]|[learner]\ncommand = [\"$PWD/target/release/learner\"]|" \
        "scenarios/$name.toml" > "$runs/$name-near-1.toml"
    if grep -q '^\[reward\]' "$runs/$name-near-1.toml"; then
        sed -i 's/^\[reward\]/[reward]\nnear_reward = 1.0/' "$runs/$name-near-1.toml"
    else
        printf '\n[reward]\nnear_reward = 1.0\n' >> "$runs/$name-near-1.toml"
    fi
    bc_arm "$runs/$name-near-1.toml" "$name-near-1" "learned: \`$name\`, near_reward = 1, hold_gain = 0, 320 episodes (before)"
    rm -f "$out/plots/$name-near-1-curve.png"
done
# Over the module with the unit of the pursuers that learn alone (the scenario keeps the metre),
# without the face brake, and with the default exploration noise, four times the scenario's: the
# training capture rate (exploration on) against what the noise costs the module's holds.
variant_arm scenarios/train-1v1-linear.toml c-unit-0.02 "learned: \`train-1v1-linear\`, relative_unit_m = 0.02" \
    's/^algorithm = "ddpg"/algorithm = "ddpg"\nrelative_unit_m = 0.02/'
variant_arm scenarios/train-1v1-linear.toml c-unbraked "learned: \`train-1v1-linear\`, face_brake_s = 0" \
    's/^face_brake_s = .*/face_brake_s = 0.0/'
variant_arm scenarios/train-1v1-linear.toml c-sigma-0.2 \
    "learned: \`train-1v1-linear\`, exploration_sigma = 0.2 (the default)" 's/^exploration_sigma = .*/exploration_sigma = 0.2/'
# The module alone: a hovering brain whose command has no weight (paper-1v1-linear-boids.toml).
scripted scenarios/train-1v1-linear.toml hover "$runs/module-alone.toml"
sed -i 's/^policy_weight = .*/policy_weight = 0.0/' "$runs/module-alone.toml"
echo "| scripted: the module alone | $(evaluate "$runs/module-alone.toml" 25) of 500 | – | – | – | – | – | – | – |" >> "$runs/bc.md"
# The module alone without the face brake the scenario sets (scenarios/README.md, face_brake_s).
variant "$runs/module-alone.toml" module-alone-unbraked 's/^face_brake_s = .*/face_brake_s = 0.0/'
echo "| scripted: the module alone, \`face_brake_s = 0\` | $(evaluate "$runs/module-alone-unbraked.toml" 25) of 500 | – | – | – | – | – | – | – |" >> "$runs/bc.md"
scripted scenarios/train-1v1-linear-no-module.toml pure-pursuit "$runs/pure-pursuit.toml"
echo "| scripted: pure pursuit | $(evaluate "$runs/pure-pursuit.toml" 25) of 500 | – | – | – | – | – | – | – |" >> "$runs/bc.md"
echo "| bound: straight at full speed from the first tick (\`scripts/capture-bound.py\`) | $(bound scenarios/train-1v1-linear-no-module.toml 25) of 500 | – | – | – | – | – | – | – |" >> "$runs/bc.md"
{
    echo
    echo "![no module](plots/train-1v1-linear-no-module-curve.png)"
    echo "![over the module](plots/train-1v1-linear-curve.png)"
} >> "$runs/bc.md"

# --- The Python learner -----------------------------------------------------------------------
python_scenario=examples/python-learner/train-1v1.toml
scripted "$python_scenario" pure-pursuit "$runs/python-setting-pure-pursuit.toml"
read -r dir wall < <(train "$python_scenario" python-learner)
rate() { awk -F, -v from="$2" -v to="$3" 'NR > 1 && $1 > from && $1 <= to { n++; c += $5 } END { printf "%d of %d", c, n }' "$1"; }
episodes=$(($(wc -l < "$dir/curve.csv") - 1))
{
    echo
    echo "## The Python learner"
    echo
    echo "\`orchestrator up $python_scenario\` (AWR of a linear policy in numpy, \`learner.py\`, the paper's"
    echo "action, a decision every tick): $wall s in all. The actor alone flies the pursuer at 0.5 m/s"
    echo "against the linear evader at 0.25 m/s; capture 0.2 m held 0.5 s, 10 s limit."
    echo
    echo "| | captures |"
    echo "|---|---:|"
    echo "| training, first 40 episodes (exploration on) | $(rate "$dir/curve.csv" 0 40) |"
    echo "| training, last 40 episodes (exploration on) | $(rate "$dir/curve.csv" $((episodes - 40)) "$episodes") |"
    echo "| evaluation of the trained actor, 2 × 20 | $(captures "$dir/eval/eval.csv") of 40 |"
    echo "| pure pursuit in the same setting, 2 × 20 | $(evaluate "$runs/python-setting-pure-pursuit.toml" 2) of 40 |"
    echo
    echo "![learning curve](plots/python-learner-curve.png)"
} > "$runs/python.md"
cat "$runs/head.md" "$runs/a.md" "$runs/bc.md" "$runs/python.md" > "$out/learning.md"
echo "wrote $out/learning.md"
