#!/usr/bin/env bash
# The paper's Tables 3–6, as far as this system can rerun them: trains the 1v1 pursuer with
# self-play (scenarios/self-play-1v1.toml), the same pursuer without self-play (the same scenario
# with a linear evader throughout, as many episodes) and without the bio-inspired module, then
# evaluates every pursuer 5 trials × 20 episodes against the linear, the random and the
# self-play-trained evader, beside the scripted baselines; writes docs/reproduction.md (with the
# paper's published figures beside ours) and trajectory plots into docs/results/plots/.
# About 15 minutes on 2 cores.
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build --release --workspace --bins
orch=./target/release/orchestrator
out=docs/reproduction.md
plots=docs/results/plots
mkdir -p "$plots"
runs=$(mktemp -d)
trap 'rm -rf "$runs"' EXIT
began_all=$(date +%s)
now() { date +%s.%N; }
took() { awk -v a="$1" -v b="$2" 'BEGIN { printf "%.0f", b - a }'; }
run_dir_of() { sed -n 's/^run: //p' | tail -1; }

# --- Training -------------------------------------------------------------------------------
sp_scenario=scenarios/self-play-1v1.toml
t0=$(now)
sp_dir=$("$orch" up "$sp_scenario" --runs-dir "$runs" | run_dir_of)
sp_s=$(took "$t0" "$(now)")
sp_episodes=$(($(wc -l < "$sp_dir/episodes.csv") - 1))

# Without self-play: the same scenario, networks, rules and number of episodes; the pursuer learns
# throughout against an evader in uniform linear motion (the paper trains it "in a manner
# consistent with non-self-play experimental designs").
without_self_play() {
    sed -e '/^\[self_play\]/,/^$/d' -e "s/^name = .*/name = \"$1\"/" -e "s/^episodes = .*/episodes = $sp_episodes/" "$sp_scenario" |
        awk '/^role = "evader"/ { evader = 1 } evader && /^brain = / { $0 = "brain = \"linear\""; evader = 0 } { print }'
}
without_self_play train-1v1-no-self-play > "$runs/no-self-play.toml"
without_self_play train-1v1-no-module |
    sed -e 's/^policy_weight = .*/policy_weight = 1.0/' -e 's/^apollonius_weight = .*/apollonius_weight = 0.0/' > "$runs/no-module.toml"
t0=$(now)
nsp_dir=$("$orch" up "$runs/no-self-play.toml" --runs-dir "$runs" | run_dir_of)
nsp_s=$(took "$t0" "$(now)")
t0=$(now)
nm_dir=$("$orch" up "$runs/no-module.toml" --runs-dir "$runs" | run_dir_of)
nm_s=$(took "$t0" "$(now)")

# --- Evaluation -----------------------------------------------------------------------------
# One protocol for every cell: capture within 0.2 m held 5 s, a 20 s limit (the paper's hold and
# limit; its 3 cm radius cannot be held by two airframes that touch at 0.12 m), the floor ends an
# episode, the self-play scenario's arena and spawn boxes, 5 trials x 20 episodes, exploration off.
# eval_scenario NAME PURSUER EVADER: PURSUER is pure-pursuit | module | actor:<weights>:<policy
# weight>:<apollonius weight>; EVADER is linear | random | self-play.
eval_scenario() {
    local name=$1 pursuer=$2 evader=$3 pw=1.0 aw=0.0 pbrain pweights="" ebrain eweights="" target="" record=false
    case $pursuer in
        pure-pursuit) pbrain=pure-pursuit ;;
        module) pbrain=hover pw=0.0 aw=1.0 ;;
        actor:*) IFS=: read -r _ w pw aw <<< "$pursuer"; pbrain=actor pweights="weights = \"$w\"" ;;
    esac
    case $evader in
        linear | random) ebrain=$evader ;;
        self-play)
            ebrain=actor eweights="weights = \"$sp_dir/pool/evader.weights\""
            # Its own goal stays: reaching the safe area ends the episode uncaptured.
            target=$(sed -n 's/^safe_area = \(.*\)/evader_target = \1/p' "$sp_scenario")
            ;;
    esac
    [ "$name" = table6-1v1-self-play ] && record=true
    cat << EOF
name = "$name"
seed = 2024

[episode]
capture_radius = 0.2
hold_s = 5.0
max_s = 20.0
end_on_collision = ["floor"]
$target

[run]
episodes = 20
record = $record

[controller]
policy_weight = $pw
apollonius_weight = $aw

[learner]
$(grep '^hidden = ' "$sp_scenario")

[[team]]
role = "pursuer"
brain = "$pbrain"
$pweights
max_speed = 0.5
initial_speed = [0.0, 0.5]
$(awk '/^role = "pursuer"/ { p = 1 } /^role = "evader"/ { p = 0 } p && /^spawn_/' "$sp_scenario")

[[team]]
role = "evader"
brain = "$ebrain"
$eweights
max_speed = 0.5
initial_speed = [0.0, 0.5]
$(awk '/^role = "evader"/ { e = 1 } e && /^spawn_/' "$sp_scenario")
EOF
}
# evaluate NAME PURSUER EVADER: prints "a, b, c, d, e (min~max)", the captures per trial.
evaluate() {
    eval_scenario "$@" > "$runs/$1.toml"
    local dir
    dir=$("$orch" eval "$runs/$1.toml" --runs-dir "$runs" | run_dir_of)
    if [ "$1" = table6-1v1-self-play ]; then
        for f in "$dir"/trial-1/plots/arena0-episode0*.png; do cp "$f" "$plots/self-play-1v1-$(basename "$f")"; done
    fi
    awk -F, 'NR > 1 { c[NR - 1] = $3; if (min == "" || $3 < min) min = $3; if ($3 > max) max = $3 }
        END { s = c[1]; for (i = 2; i in c; i++) s = s ", " c[i]; printf "%s (%s~%s)", s, min, max }' "$dir/eval.csv"
}
sp_pursuer="actor:$sp_dir/pool/pursuer.weights:0.3:1.0"
nsp_pursuer="actor:$nsp_dir/pursuer.weights:0.3:1.0"
nm_pursuer="actor:$nm_dir/pursuer.weights:1.0:0.0"
t0=$(now)
declare -A cell
for evader in linear random self-play; do
    cell[sp-$evader]=$(evaluate "table-sp-$evader" "$sp_pursuer" "$evader")
    cell[nsp-$evader]=$(evaluate "table-nsp-$evader" "$nsp_pursuer" "$evader")
done
tables_s=$(took "$t0" "$(now)")
t0=$(now)
pp=$(evaluate table6-1v1-pure-pursuit pure-pursuit linear)
module=$(evaluate table6-1v1-module module linear)
nomod=$(evaluate table6-1v1-no-module "$nm_pursuer" linear)
boidspe=${cell[nsp-linear]}
selfplay=$(evaluate table6-1v1-self-play "$sp_pursuer" linear)
# 4v1, scripted: the paper's 4v1 scenarios as they are (default spawn boxes, walls end episodes).
captures_of() {
    local dir
    dir=$("$orch" eval "$1" --runs-dir "$runs" | run_dir_of)
    awk -F, 'NR > 1 { c[NR - 1] = $3; if (min == "" || $3 < min) min = $3; if ($3 > max) max = $3 }
        END { s = c[1]; for (i = 2; i in c; i++) s = s ", " c[i]; printf "%s (%s~%s)", s, min, max }' "$dir/eval.csv"
}
pp4=$(captures_of scenarios/paper-4v1-linear.toml)
module4=$(captures_of scenarios/paper-4v1-linear-boids.toml)
table6_s=$(took "$t0" "$(now)")
phases=$(sed 's/,/ | /g; s/^/| /; s/$/ |/' "$sp_dir/phases.csv")
header_cols=$(head -1 "$sp_dir/phases.csv" | tr -cd ',' | wc -c)
phases_rule="|$(for _ in $(seq 0 "$header_cols"); do printf -- '---|'; done)"

{
    echo "# Reproduction of the paper's Tables 3–6"
    echo
    echo "Written by \`scripts/reproduce.sh\` at commit $(git rev-parse --short HEAD) on $(nproc) cores"
    echo "($(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | sed 's/^ //')), $(took "$began_all" "$(date +%s)") s in all. Every number below comes"
    echo "from runs that script made; the paper's published figures stand beside them, marked as such."
    echo
    echo "## Protocol and deviations"
    echo
    echo "- Every cell: 5 trials × 20 episodes (\`orchestrator eval\`), learning and exploration off, trial k"
    echo "  seeded derive_seed(2024, k). A capture: a pursuer within **0.2 m** of the evader held **5 s**, within"
    echo "  **20 s**. The paper's 3 cm cannot be held by two cf2x airframes, which touch at 0.12 m centre to"
    echo "  centre. The floor ends an episode as a crash; walls do not (the self-play scenario's rule)."
    echo "- Arena: 6 × 6 × 3 m; 1v1 spawn boxes: the pursuer in the south-east corner region, the evader in the"
    echo "  middle (\`$sp_scenario\`). Both 0.5 m/s at full action."
    echo "- Pursuers learned with DDPG (hidden [64, 64], this repository's defaults otherwise) on the"
    echo "  velocity action, through the Boids/Apollonius module (command = 0.3 × action + 1.0 × Apollonius"
    echo "  steering) except where the row says \"without the module\". The paper gives no reward constants;"
    echo "  ours are in the scenario files."
    echo "- **Self-play** (\`orchestrator up $sp_scenario\`, $sp_s s): the phase machine of the paper's"
    echo "  Fig. 6 with a gate of 3 successes in the last 6 episodes and a budget of 10⁶ steps; the phases it"
    echo "  went through are below. Its training rules differ from the evaluation's: capture held 0.5 s,"
    echo "  10 s episodes (a 5 s hold within 20 s gives the learners too few successes to gate on)."
    echo "- **Without self-play** ($nsp_s s): the same scenario, networks and rules, the pursuer learning in"
    echo "  all $sp_episodes episodes (as many as the self-play run played) against the linear evader."
    echo "- **The self-play-trained evader** is the pool's last evader (\`pool/evader.weights\`); reaching its"
    echo "  safe area ends an episode uncaptured."
    echo "- Not reproduced: the paper's 1-D scenario (Figs. 7–8; this simulator has no 1-D mode) and its four"
    echo "  published baselines (PSO-M3DDPG, DualCL, RL-CombatA3C, batA3C: no code to rerun)."
    echo
    echo "Self-play's phases (\`phases.csv\`):"
    echo
    head -1 <<< "$phases"
    echo "$phases_rule"
    tail -n +2 <<< "$phases"
    echo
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
    echo "## Table 6: captures per trial of 20 against the linear evader"
    echo
    echo "Evaluation: $table6_s s. The 1v1 rows use the protocol above; the 4v1 scripted rows run"
    echo "\`scenarios/paper-4v1-linear.toml\` and \`paper-4v1-linear-boids.toml\` as they are (0.2 m held 5 s"
    echo "within 20 s; default spawn boxes; walls end episodes too)."
    echo
    echo "| scenario | model | trials 1–5 (ours) | trials 1–5 (paper, published) |"
    echo "|---|---|---|---|"
    echo "| 1v1 | pure pursuit | $pp | – |"
    echo "| 1v1 | scripted Boids + Apollonius (the module alone) | $module | – |"
    echo "| 1v1 | DDPG without the module ($nm_s s of training) | $nomod | – |"
    echo "| 1v1 | Boids-PE: DDPG + Boids/Apollonius, no self-play | $boidspe | 18, 15, 17, 17, 16 |"
    echo "| 1v1 | Boids-PE + self-play | $selfplay | – |"
    echo "| 1v1 | PSO-M3DDPG | not rerun | 12, 14, 14, 12, 15 |"
    echo "| 1v1 | DualCL | not rerun | 10, 11, 10, 8, 12 |"
    echo "| 1v1 | RL-CombatA3C | not rerun | 15, 15, 16, 14, 15 |"
    echo "| 4v1 | pure pursuit | $pp4 | – |"
    echo "| 4v1 | scripted Boids + Apollonius (the module alone) | $module4 | – |"
    echo "| 4v1 | DDPG without the module, Boids-PE, Boids-PE + self-play | not run yet | Boids-PE: 19, 18, 19, 17, 20 |"
    echo "| 4v1 | PSO-M3DDPG | not rerun | 16, 16, 14, 15, 15 |"
    echo "| 4v1 | DualCL | not rerun | 12, 11, 13, 12, 14 |"
    echo "| 4v1 | RL-CombatA3C | not rerun | 18, 19, 18, 17, 17 |"
    echo
    echo "The paper's Table 6 does not say which evader its rows face, and its text extraction garbles the"
    echo "continued part: the 4v1 RL-CombatA3C and Boids-PE rows are read from it as printed above; its"
    echo "batA3C rows are unreadable (its text gives averages of 13 captures in both settings)."
    echo
    echo "## Trajectories"
    echo
    echo "The first episode of the Boids-PE + self-play evaluation (1v1, 3-D; the paper's Figs. 9–10):"
    echo
    for f in "$plots"/self-play-1v1-arena0-episode0*.png; do
        [ -e "$f" ] && echo "![$(basename "$f" .png)](results/plots/$(basename "$f"))"
    done
    echo
    echo "Regenerate: \`scripts/reproduce.sh\`."
} > "$out"
echo "wrote $out"
