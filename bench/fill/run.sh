#!/usr/bin/env bash
# The free-fall fill heights behind consts::FILL_BULK_FACTOR (process::feasibility::fill):
# bic's settling of N balls of d mm, seeds 1..S, the top of the highest ball when settling
# ends (or the settling check's refusal: the fill jammed above the 40 mm lid). Writes
# data/dem/fill/fills.csv; `cargo test --release fill_model` refits the constants from it.
# About 4 minutes on one core.
set -euo pipefail
cd "$(dirname "$0")/../.."
cargo build --release --example bed_height
bin=target/release/examples/bed_height
out=data/dem/fill/fills.csv
mkdir -p "$(dirname "$out")"
tmp=$(mktemp "$out.XXXX")
{
  echo "# bic free-fall fill heights (bench/fill/run.sh, bic $(git rev-parse --short HEAD)): hertz, default settling, 40 x 40 mm chamber"
  first=--header
  while read -r d n s; do
    "$bin" "$d" "$n" "$s" $first
    first=
  done <<'ROWS'
3 310 3
3 589 3
3 1365 3
3 1800 2
5 64 3
5 125 3
5 188 3
5 250 3
5 307 3
5 338 3
7 24 3
7 46 3
7 68 3
7 90 3
7 107 3
7 121 3
10 8 3
10 16 3
10 23 3
10 31 3
10 37 3
10 40 3
12 5 4
12 10 4
12 14 4
12 18 4
12 22 4
13.3 8 4
13.3 12 4
13.3 15 4
15 2 4
15 5 4
15 7 4
15 8 6
15 9 6
15 10 6
15 11 6
17 3 4
17 4 4
17 5 4
17 6 4
17 7 4
18 3 4
18 4 4
20 1 4
20 2 4
20 3 4
20 4 4
25 1 2
ROWS
} >"$tmp"
mv "$tmp" "$out"
echo "wrote $out"
