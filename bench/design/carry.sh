#!/usr/bin/env bash
# Carry an interrupted design row to the next session (a new checkout keeps only what is
# committed): trim its checkpoint of the impacts before the statistics window (which no
# committed output uses) with bench/design/trim_checkpoint.rs built against the pinned
# sweep commit, so that the checkpoint is the run's state (~9 MB for 1 mm) and can be
# committed with `git add -f`. Stop the row first (SIGINT to its sweep: it writes its
# checkpoint and exits 75); bench/design/run.sh resumes it from the committed file.
#   usage: bench/design/carry.sh ROW_DIR...   (e.g. data/dem/design/hertz/d1_n15921_s1)
set -euo pipefail
cd "$(dirname "$0")/../.."
COMMIT=$(sed -n 's/^COMMIT=//p' bench/design/run.sh)
wt=target/sweep/src
[ -d "$wt" ] || git worktree add --detach "$wt" "$COMMIT"
mkdir -p "$wt/examples"
cp bench/design/trim_checkpoint.rs "$wt/examples/trim_checkpoint.rs"
(cd "$wt" && cargo build --release --example trim_checkpoint)
for d in "$@"; do
  "$wt/target/release/examples/trim_checkpoint" "$d"
done
