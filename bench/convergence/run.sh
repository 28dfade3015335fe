#!/usr/bin/env bash
# Convergence study of the process statistics in the step size (docs/accuracy.md).
# Runs `bic simulate` for every (law, condition, steps per contact, seed) in order, one
# at a time on one thread; a finished run (summary.json) is skipped, an interrupted one
# (checkpoint.bin) resumed, so the script can be killed and restarted at any point.
#   usage: [SPCS="10 15 20"] [SEEDS="2 3"] [LAWS=linear] bench/convergence/run.sh [BIC_BINARY] [OUT_ROOT]
# SPCS, SEEDS and LAWS narrow the grid (e.g. the seed spread of linear 3 mm / 590 from
# its cheap settings: the decision pools the seed sd over all settings of a condition).
set -euo pipefail
cd "$(dirname "$0")/../.."
bic=${1:-target/release/bic}
root=${2:-data/dem/convergence}
spcs=${SPCS:-10 15 20 30 50 100 200}
seeds=${SEEDS:-1 2 3}
export RAYON_NUM_THREADS=1
# law | condition name | simulate arguments (amount and protocol) shared by every step size
cases=(
  "hertz|d5_n125|--d 5 --balls 125 --time 1.0 --window 0.5"
  "hertz|d3_n590|--d 3 --balls 590 --time 0.5 --window 0.3"
  "linear|d5_n125|--d 5 --balls 125 --time 0.3 --window 0.2"
  "linear|d3_n590|--d 3 --balls 590 --time 0.15 --window 0.1"
)
# Law by law (hertz first: it sets the default the design sweep runs at), then condition
# by condition in the order above (the cheap 5 mm bed's three seeds first), seed by seed.
for want in ${LAWS:-hertz linear}; do
 for c in "${cases[@]}"; do
  IFS='|' read -r law name args <<<"$c"
  [ "$law" = "$want" ] || continue
  for seed in $seeds; do
    for spc in $spcs; do
      dir="$root/$law/${name}_spc${spc}_seed${seed}"
      if [ -f "$dir/summary.json" ]; then continue; fi
      echo "$(date -u +%FT%TZ) start $dir" >&2
      if [ -f "$dir/checkpoint.bin" ]; then
        "$bic" simulate --resume "$dir" >"$dir.log" 2>&1
      else
        mkdir -p "$(dirname "$dir")"
        # shellcheck disable=SC2086
        "$bic" simulate $args --law "$law" --steps-per-contact "$spc" \
          --settle-steps-per-contact 10 --seed "$seed" --out "$dir" >"$dir.log" 2>&1
      fi
      echo "$(date -u +%FT%TZ) done  $dir" >&2
    done
  done
 done
done
