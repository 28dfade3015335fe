#!/usr/bin/env bash
# Paired throughput of two bic binaries (e.g. before and after an engine change): ROUNDS
# alternating rounds of `bic bench` (one thread, the same case and dt for both), order
# flipped every round so a drift of the machine's speed falls on both alike. Prints each
# block's particle-steps per second, per-round ratios B/A and the median ratio; the last
# line is `ratio_median=...`. Stop other work on the machine first (`kill -STOP` a
# background run, `kill -CONT` after): the ratio is only as good as the quiet.
#   usage: bench/ab/run.sh BIN_A BIN_B [ROUNDS] [bic bench args...]
#   e.g.   bench/ab/run.sh /tmp/old/bic target/release/bic 7 --d 5 --balls 125 --dt 5.3e-7
set -euo pipefail
a=$1 b=$2 rounds=${3:-7}
shift $(( $# < 3 ? $# : 3 ))
args=("$@")
[ ${#args[@]} -gt 0 ] || args=(--d 5 --balls 125)
export RAYON_NUM_THREADS=1
rate() { "$1" bench "${args[@]}" --threads 1 --repeats 3 2>/dev/null | sed -n 's/.*median \([0-9.e+]*\) particle-steps.*/\1/p' | tail -1; }
ratios=()
for r in $(seq 1 "$rounds"); do
  if (( r % 2 )); then ra=$(rate "$a"); rb=$(rate "$b"); else rb=$(rate "$b"); ra=$(rate "$a"); fi
  q=$(python3 -c "print(f'{$rb / $ra:.4f}')")
  ratios+=("$q")
  echo "round $r: A $ra  B $rb  B/A $q"
done
python3 - "${ratios[@]}" <<'PY'
import statistics, sys
v = [float(x) for x in sys.argv[1:]]
print(f"ratios {' '.join(f'{x:.3f}' for x in v)}; min {min(v):.3f} max {max(v):.3f}")
print(f"ratio_median={statistics.median(v):.4f}")
PY
