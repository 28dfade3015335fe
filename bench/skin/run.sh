#!/usr/bin/env bash
# Calibration of the Verlet skin rule (`neighbors::skin_for`, docs/performance.md "Skin"):
# `bic bench` particle-steps per second against the skin at several step sizes, one
# thread, rounds alternating over the skins so that the machine's drift spreads evenly.
#   usage: bench/skin/run.sh [BIC] [ROUNDS] > skin.tsv
set -euo pipefail
cd "$(dirname "$0")/../.."
bic=${1:-target/release/bic}
rounds=${2:-3}
export RAYON_NUM_THREADS=1
cases=("5 125 1" "3 590 0.25")
skins=${SKINS:-"0.015 0.025 0.035 0.05 0.07"}
printf 'd_mm\tballs\tspc\tskin_d\tround\tparticle_steps_per_s\tbuilds_per_sim_s\n'
for round in $(seq 1 "$rounds"); do
  for c in "${cases[@]}"; do
    read -r d n cyc <<<"$c"
    for spc in 10 20 50; do
      for k in $skins; do
        "$bic" bench --d "$d" --balls "$n" --steps-per-contact "$spc" --skin-d "$k" --block-cycles "$cyc" \
          --repeats 3 --json |
          python3 -c "import json,sys; r=json.load(sys.stdin); print('\t'.join(map(str,[$d,$n,$spc,$k,$round,r['median_particle_steps_per_s'],round(r['list_builds_per_simulated_s'])])))"
      done
    done
  done
done
