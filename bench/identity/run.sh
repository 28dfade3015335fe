#!/usr/bin/env bash
# Byte-identity check for refactors of the engine (issue 22's constraint): runs a fixed
# set of cases with one binary and writes the SHA-256 of every output file, wall-clock
# fields (and run.json's pid and start time) removed, to OUT/hashes.txt. Run it with the code before and after a change and
# `diff` the two files: any difference is a changed result.
#   usage: bench/identity/run.sh BIC_BINARY OUT_DIR
# Cases: 60-ball runs of both laws (serial path), a 2,000-ball 2 mm run on 2 threads
# (parallel path, one size; mixed sizes are covered by tests/engine.rs); `bic impact --json` for both
# laws against the wall and a ball, and oblique on the wall.
set -euo pipefail
bic=$(realpath "$1")
out=$2
rm -rf "$out" && mkdir -p "$out"
cd "$out"
RAYON_NUM_THREADS=1 "$bic" simulate --d 5 --balls 60 --time 0.12 --window 0.06 --seed 3 --out s60 >/dev/null 2>&1
RAYON_NUM_THREADS=1 "$bic" simulate --d 5 --balls 60 --law linear --time 0.06 --window 0.03 --seed 3 --out s60lin >/dev/null 2>&1
RAYON_NUM_THREADS=2 "$bic" simulate --d 2 --balls 2000 --time 0.06 --window 0.03 --seed 5 --out p2000 >/dev/null 2>&1
for law in hertz linear; do
  for t in wall ball; do
    "$bic" impact --law "$law" --target "$t" --json >"impact_${law}_${t}.json"
  done
  "$bic" impact --law "$law" --target wall --angle-deg 30 --json >"impact_${law}_wall_30.json"
done
# Wall-clock fields out of the summaries (everything else must be the same bits).
for s in */summary.json; do
  python3 - "$s" <<'PY'
import json, sys
p = sys.argv[1]
d = json.load(open(p))
r = d.get("run", {})
for k in list(r):
    if "wall" in k or "per_s" in k or k in ("threads", "stage_wall_s"):
        r.pop(k)
json.dump(d, open(p, "w"), indent=1, sort_keys=True)
PY
done
# The writing process's pid and start time out of run.json (they differ on every run).
for s in */run.json; do
  python3 - "$s" <<'PY'
import json, sys
p = sys.argv[1]
d = json.load(open(p))
for k in ("pid", "started_unix_s"):
    d.pop(k, None)
json.dump(d, open(p, "w"), indent=1, sort_keys=True)
PY
done
find . -type f ! -name checkpoint.bin ! -name hashes.txt | sort | xargs sha256sum >hashes.txt
wc -l <hashes.txt
