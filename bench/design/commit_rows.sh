#!/usr/bin/env bash
# Stage the decision design's finished rows for a commit: for every row folder under
# data/dem/design/<law>/ with a summary.json, derive impact_histogram_top.csv (the pinned
# sweep binary predates it) and `git add` summary.json, substrate_map.csv and the
# histogram. Then print the rows done and their wall time (summary run.wall_time_s: a
# resumed row counts only its last process). Touches nothing of a row still running.
#   usage: bench/design/commit_rows.sh [BIC]     (BIC: default target/release/bic)
set -euo pipefail
cd "$(dirname "$0")/../.."
bic=${1:-target/release/bic}
for s in data/dem/design/*/*/summary.json; do
  row=$(dirname "$s")
  [ -f "$row/impact_histogram_top.csv" ] || "$bic" report --histograms "$row" >/dev/null
  git add "$row/summary.json" "$row/substrate_map.csv" "$row/impact_histogram_top.csv"
done
python3 - <<'PY'
import glob, json
rows = sorted(glob.glob("data/dem/design/*/*/summary.json"))
wall = 0.0
for p in rows:
    wall += json.load(open(p))["run"].get("wall_time_s", 0.0)
names = [p.split("/")[-2] for p in rows]
print(f"{len(rows)} rows done, {wall / 3600:.2f} core-hours (last process of each): " + ", ".join(names))
PY
