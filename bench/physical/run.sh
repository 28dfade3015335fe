#!/usr/bin/env bash
# The physical preset (`--preset physical`: Hertz–Mindlin, no tension, a yielding CP Ti
# substrate under Thornton's law) over the paper's d series at 19 % and 5 mm / 125 balls,
# for docs/reproduction.md's "physically best" column (issue 24). Same rows and per-row
# protocol as data/conditions/paper_table2.csv's d series (1 mm left out for cost).
# Resumable: rerun after any stop. The binary is pinned to COMMIT (rebuilt in a worktree
# when missing) so every row comes from the same code.
#   usage: nohup bench/physical/run.sh &
set -euo pipefail
cd "$(dirname "$0")/../.."
COMMIT=04dc750
bin=target/physical/bic
if ! [ -x "$bin" ] || [ "$(cut -c1-7 target/physical/COMMIT 2>/dev/null)" != "$COMMIT" ]; then
  wt=target/physical/src
  [ -d "$wt" ] || git worktree add --detach "$wt" "$COMMIT"
  (cd "$wt" && cargo build --release)
  mkdir -p target/physical
  cp "$wt/target/release/bic" "$bin"
  git rev-parse "$COMMIT" >target/physical/COMMIT
fi
export RAYON_NUM_THREADS=${RAYON_NUM_THREADS:-1}
exec nice -n 10 "$bin" sweep data/conditions/paper_table2.csv --out data/dem/physical \
  --preset physical --skip d1_n15921,d5_n64,d5_n188,d5_n250,d5_n307 \
  >>target/physical/sweep.log 2>&1
