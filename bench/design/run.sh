#!/usr/bin/env bash
# The decision design (data/conditions/design.csv, issue 20): one sweep under the
# converged defaults, run once in the background across sessions. Resumable: a finished
# row is skipped, an interrupted one resumes from its checkpoint, so rerun this script
# after any stop. The binary is pinned to one commit (COMMIT below) so that every row,
# resumed or not, comes from the same code; it is rebuilt in a worktree when missing.
#   usage: nohup bench/design/run.sh [ROWS] &
#   ROWS: all (default) | no1mm | no2mm | small | a regex matching whole row names
#         ('d2_n2932_s3', 'd2_n2932_s[23]')
# The pinned binary predates the sweep's row locks: two processes at once (one per core)
# must run disjoint rows, e.g. no1mm beside a regex of the row its cost order reaches
# last, or two regexes. A row run by two processes at once is computed twice and both
# move it into place (the same bits: runs are deterministic, but it wastes a core).
set -euo pipefail
cd "$(dirname "$0")/../.."
COMMIT=fc585014
rows=${1:-all}
bin=target/sweep/bic
if ! [ -x "$bin" ] || [ "$(cat target/sweep/COMMIT 2>/dev/null | cut -c1-8)" != "$COMMIT" ]; then
  wt=target/sweep/src
  [ -d "$wt" ] || git worktree add --detach "$wt" "$COMMIT"
  (cd "$wt" && cargo build --release)
  mkdir -p target/sweep
  cp "$wt/target/release/bic" "$bin"
  git rev-parse "$COMMIT" >target/sweep/COMMIT
fi
csv=data/conditions/design.csv
if [ "$rows" = no1mm ]; then
  # Everything but the three 1 mm rows (15,921 balls, ~2/3 of the cost), so that the
  # surface's 34 nodes fill first; the full file then adds only the 1 mm rows.
  grep -v '^d1_' "$csv" >target/sweep/design_no1mm.csv
  csv=target/sweep/design_no1mm.csv
elif [ "$rows" = no2mm ]; then
  # Also without the 2 mm rows (1,047-4,607 balls, hours each on one core): the 3-20 mm
  # nodes cost about two hours in all, so the surface's shape is there first. A row's
  # result does not depend on which file lists it (one pinned binary, one row each).
  grep -v '^d[12]_' "$csv" >target/sweep/design_no2mm.csv
  csv=target/sweep/design_no2mm.csv
elif [ "$rows" != all ] && [ "$rows" != small ]; then
  # One file per regex: two processes must not share (or overwrite) their row file.
  sel=target/sweep/design_rows_$(printf '%s' "$rows" | md5sum | cut -c1-8).csv
  awk -F, -v re="$rows" '/^#|^name,/ || $1 ~ ("^(" re ")$")' "$csv" >"$sel"
  [ "$(grep -c -v -E '^#|^name,' "$sel")" -gt 0 ] ||
    { echo "no row of $csv matches $rows" >&2; exit 2; }
  csv=$sel
elif [ "$rows" = small ]; then
  # Everything but 1 mm and the 2 mm rows above 2,000 balls: beside `no1mm` on the other
  # core it takes the cheap 2 mm rows, which `no1mm`'s cost order reaches last (hours
  # later, when they are complete and skipped).
  grep -v -E '^d1_|^d2_n(2932|3874|4607)_' "$csv" >target/sweep/design_small.csv
  csv=target/sweep/design_small.csv
fi
export RAYON_NUM_THREADS=${RAYON_NUM_THREADS:-1}
exec nice -n 10 "$bin" sweep "$csv" --out data/dem/design >>target/sweep/sweep.log 2>&1
