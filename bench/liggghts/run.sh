#!/usr/bin/env bash
# Side-by-side throughput of bic and LIGGGHTS 3.8 on the paper's case (125 ZrO2 balls of
# 5 mm in the vibrating closed cylinder), one core each, same dt, same steps, per contact
# law. Prints particle-steps per second of every timed block, the medians, and the ratio
# bic / LIGGGHTS; the last line is `ratio_hertz=... ratio_linear=...`.
#
#   bash bench/liggghts/run.sh                      # bic bench's default window, 5 blocks
#   STEPS=2000 REPEATS=2 bash bench/liggghts/run.sh # smoke test
#
# The window is bic bench's: settle by bic's criterion (LIGGGHTS settles for the same
# simulated time at the same settling step), one untimed block of vibration, then REPEATS
# timed blocks (hertz: one whole 20 Hz cycle each; linear: 1/20 cycle).
#
# Environment:
#   REPEATS   timed blocks per law and code (default 5)
#   ROUNDS    alternate bic and LIGGGHTS this many times per law (default 1); the medians
#             and the ratio are over the blocks of every round, so a slow drift of a shared
#             machine's speed falls on both codes alike (the per-round ratios are printed)
#   STEPS     steps per timed block (default: bic bench's, one cycle hertz, 1/20 linear)
#   LAWS      laws to run (default "hertz linear")
#   BIC       bic executable (default <repo>/target/release/bic; build it with
#             `cargo build --release` first)
#   LIGGGHTS  LIGGGHTS executable (default: first of liggghts, lmp_serial, lmp_auto,
#             lmp_debian, lmp on PATH; installed from Debian with apt-get when none)
#   DT_HERTZ, DT_LINEAR  time step (s) for both codes; default: bic's default for the law
#   SKIN      LIGGGHTS neighbour skin in m (default 0.0005 = 0.1 d, its fastest measured;
#             bic uses 0.025 d, its own fastest; LIGGGHTS at 0.000125 was 1.5x slower,
#             see docs/performance.md)
#   SEED      seed of the grid jitter on the LIGGGHTS side (default 1)
#   PIN       CPU number to pin both codes to with taskset (default: no pinning)
#   OUT       folder for logs and JSON (default: a new /tmp/bic-liggghts.XXXXXX)
# Run it under `nice` on a shared machine: `nice -n 10 bash bench/liggghts/run.sh`.
set -euo pipefail

HERE=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
ROOT=$(cd "$HERE/../.." && pwd)
REPEATS=${REPEATS:-5}
ROUNDS=${ROUNDS:-1}
STEPS=${STEPS:-}
LAWS=${LAWS:-"hertz linear"}
BIC=${BIC:-$ROOT/target/release/bic}
SEED=${SEED:-1}
SKIN=${SKIN:-0.0005}
PIN=${PIN:-}
OUT=${OUT:-$(mktemp -d /tmp/bic-liggghts.XXXXXX)}
mkdir -p "$OUT"

# Scenario (must match bic's Condition::paper(5 mm, 125 balls) and consts.rs).
D_MM=5
BALLS=125
CHAMBER_R=0.020
RHO=6000
YOUNG=2.1e11
POISSON=0.31
REST=0.5

# One core for both: no OpenMP threads, LIGGGHTS as a single MPI rank (no mpirun),
# bic with --threads 1. OpenMPI's singleton start refuses root unless told.
export OMP_NUM_THREADS=1 RAYON_NUM_THREADS=1
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1
export OMPI_MCA_rmaps_base_oversubscribe=1

die() { echo "run.sh: $*" >&2; exit 1; }

case "$REPEATS" in '' | *[!0-9]* | 0) die "REPEATS=$REPEATS must be a positive integer" ;; esac
case "$ROUNDS" in '' | *[!0-9]* | 0) die "ROUNDS=$ROUNDS must be a positive integer" ;; esac
[ -z "$STEPS" ] || case "$STEPS" in *[!0-9]* | 0) die "STEPS=$STEPS must be a positive integer" ;; esac
[ -x "$BIC" ] || die "no bic executable at $BIC (cargo build --release, or set BIC=...)"

pin=()
if [ -n "$PIN" ]; then
    command -v taskset >/dev/null || die "PIN is set but taskset is missing"
    pin=(taskset -c "$PIN")
fi

# ---- 1. LIGGGHTS: find it, or install the Debian package ----
find_liggghts() {
    local c
    if [ -n "${LIGGGHTS:-}" ]; then
        command -v "$LIGGGHTS" && return 0
        return 1
    fi
    for c in liggghts lmp_serial lmp_auto lmp_debian lmp; do
        if command -v "$c" >/dev/null 2>&1; then
            # `lmp` may be plain LAMMPS: accept only a LIGGGHTS build with fix wall/gran.
            local help
            help=$(cd "$OUT" && "$c" -log none -h 2>&1 || true) # -h alone writes ./log.liggghts
            if [[ $help == *LIGGGHTS* && $help == *wall/gran* ]]; then
                command -v "$c"
                return 0
            fi
        fi
    done
    return 1
}

if ! LMP=$(find_liggghts); then
    [ -z "${LIGGGHTS:-}" ] || die "LIGGGHTS=$LIGGGHTS is not an executable"
    command -v apt-get >/dev/null || die "LIGGGHTS not found and apt-get is not available"
    sudo=()
    [ "$(id -u)" -eq 0 ] || sudo=(sudo)
    echo "# installing LIGGGHTS from Debian (apt-get install liggghts)" >&2
    "${sudo[@]}" apt-get update >&2
    DEBIAN_FRONTEND=noninteractive "${sudo[@]}" apt-get install -y liggghts >&2
    LMP=$(find_liggghts) || die "liggghts installed but no executable found (tried liggghts, lmp_*)"
fi
LMP_VERSION=$({ "$LMP" -log none -h 2>&1 || true; } | sed -n 's/^LIGGGHTS (Version \(.*\), compiled.*/\1/p' | sed -n 1p)

# ---- 2. the ball grid of bic (src/process/protocol.rs: grid_positions) ----
# Same layer pattern, gap (d/4), jitter (0.2 gap, uniform) and side-wall clamp; the
# jitter draws come from awk's generator, not bic's ChaCha8, so the positions differ
# within the jitter while the packing is the same.
GRID=$OUT/grid.in
awk -v seed="$SEED" -v dmm="$D_MM" -v Rc="$CHAMBER_R" -v balls="$BALLS" -v jitter=0.2 '
BEGIN {
  srand(seed); d = dmm * 1e-3; r = d / 2; gap = 0.25 * d; s = d + gap
  rmax = Rc - r - 0.5 * gap; m = int(rmax / s); nl = 0
  for (ix = -m; ix <= m; ix++) for (iy = -m; iy <= m; iy++) {
    x = ix * s; y = iy * s
    if (sqrt(x * x + y * y) <= rmax) { lx[nl] = x; ly[nl] = y; nl++ }
  }
  j = jitter * gap; n = 0
  for (k = 0; n < balls; k++) {
    z = r + 0.5 * gap + k * s
    for (q = 0; q < nl && n < balls; q++) {
      px = lx[q] + (2 * rand() - 1) * j
      py = ly[q] + (2 * rand() - 1) * j
      pz = z + (2 * rand() - 1) * j
      rho = sqrt(px * px + py * py)
      if (rho > rmax + 0.25 * gap) { f = (rmax + 0.25 * gap) / rho; px *= f; py *= f }
      printf "create_atoms 1 single %.9e %.9e %.9e units box\n", px, py, pz
      n++
    }
  }
}' >"$GRID"

# ---- linear-law coefficients, as bic computes them (src/dem/contact.rs) ----
# Kn = (4/3) E* sqrt(d/4) (ball-ball R*, used for walls too), Kt = Kn / (2 (1 + nu)),
# c = 2 zeta sqrt(m* k), zeta = -ln e / sqrt(ln^2 e + pi^2), m* = m/2 (ball-ball), m (wall).
read -r KN KT GNBB GNBW GTBB GTBW < <(awk -v dmm="$D_MM" -v rho="$RHO" -v E="$YOUNG" \
    -v nu="$POISSON" -v e="$REST" 'BEGIN {
  pi = atan2(0, -1); d = dmm * 1e-3; m = rho * pi / 6 * d ^ 3
  es = E / (2 * (1 - nu ^ 2)); kn = 4 / 3 * es * sqrt(d / 4); kt = kn / (2 * (1 + nu))
  l = log(e); z = -l / sqrt(l * l + pi * pi)
  printf "%.9e %.9e %.9e %.9e %.9e %.9e\n", kn, kt, 2 * z * sqrt(m / 2 * kn), \
    2 * z * sqrt(m * kn), 2 * z * sqrt(m / 2 * kt), 2 * z * sqrt(m * kt)
}')

# median as bic reports it: sorted[n / 2] (the upper middle value for even n)
median() { tr ' ' '\n' | grep -v '^$' | sort -g | awk '{a[NR - 1] = $1} END {print a[int(NR / 2)]}'; }
fmt() { awk -v x="$1" 'BEGIN {printf "%.3e", x}'; }

declare -A RATIO
TABLE=$OUT/table.txt
: >"$TABLE"

for law in $LAWS; do
    case "$law" in hertz | linear) ;; *) die "law $law: allowed values are hertz, linear" ;; esac
    dt_var=DT_${law^^}
    dt_user=${!dt_var:-}
    all_bic="" all_lmp="" round_ratios=""
    for round in $(seq 1 "$ROUNDS"); do
        sfx=""
        [ "$ROUNDS" -eq 1 ] || sfx=".r$round"

        # ---- 3a. bic (settles untimed, vibrates one untimed block, times REPEATS blocks) ----
        bic_args=(bench --d "$D_MM" --balls "$BALLS" --law "$law" --repeats "$REPEATS" --threads 1 --json)
        [ -z "$STEPS" ] || bic_args+=(--steps "$STEPS")
        [ -z "$dt_user" ] || bic_args+=(--dt "$dt_user")
        echo "# bic: ${bic_args[*]}" >&2
        BIC_BENCH_DEBUG=1 "${pin[@]}" "$BIC" "${bic_args[@]}" >"$OUT/bic_$law$sfx.json" 2>"$OUT/bic_$law$sfx.err" ||
            { cat "$OUT/bic_$law$sfx.err" >&2; die "bic bench failed ($law)"; }
        jnum() { sed -n "s/^ *\"$1\": *\([^,]*\),*\$/\1/p" "$OUT/bic_$law$sfx.json"; }
        dt=$(jnum dt_s)
        settle_s=$(jnum settle_s)
        dtsettle=$(jnum settle_dt_s)
        warmup=$(jnum warmup_steps)
        steps=$(jnum steps_per_repeat)
        [ -n "$settle_s" ] && [ -n "$dtsettle" ] && [ -n "$warmup" ] && [ -n "$steps" ] || die "could not parse the window from $OUT/bic_$law.json"
        bic_rates=$(awk '/"particle_steps_per_s": *\[/ {on = 1; next} on && /\]/ {on = 0} on {gsub(/[ ,]/, ""); printf "%s ", $0}' "$OUT/bic_$law$sfx.json")
        [ -n "$dt" ] && [ -n "$bic_rates" ] || die "could not parse $OUT/bic_$law.json"
        grep -q '"threads": 1,' "$OUT/bic_$law$sfx.json" || die "bic did not run on 1 thread ($law)"
        bic_med=$(echo "$bic_rates" | median)
        bic_engine=$(sed -n 's/^ *"engine_only_particle_steps_per_s": *\([^,]*\),*$/\1/p' "$OUT/bic_$law$sfx.json")
        bic_state=$(sed -n 's/^pairs in list \([0-9]*\), touching \([0-9]*\), wall contacts \([0-9]*\).*/\2 \3/p' "$OUT/bic_$law$sfx.err")

        # ---- 3b. LIGGGHTS, same dt, same settling, same untimed warm-up, same blocks ----
        lmp_args=(-in "$HERE/in.vibrating_cylinder" -log "$OUT/log.$law$sfx" -screen "$OUT/screen.$law$sfx" -nocite
            -var law "$law" -var dt "$dt" -var dtsettle "$dtsettle" -var settle "$settle_s"
            -var steps "$steps" -var warmup "$warmup" -var repeats "$REPEATS" -var grid "$GRID" -var skin "$SKIN"
            -var kn "$KN" -var kt "$KT" -var gnbb "$GNBB" -var gnbw "$GNBW" -var gtbb "$GTBB" -var gtbw "$GTBW")
        echo "# LIGGGHTS: $LMP ${lmp_args[*]}" >&2
        (cd "$OUT" && "${pin[@]}" "$LMP" "${lmp_args[@]}") ||
            { tail -20 "$OUT/screen.$law$sfx" >&2; die "LIGGGHTS failed ($law), see $OUT/log.$law"; }
        # "Loop time of X on 1 procs for N steps with M atoms" after each "@@timed" marker
        lmp_rates=$(awk '/^@@timed/ {t = 1; next}
            t && /^Loop time of/ {t = 0; if ($6 != 1 || $4 <= 0) bad = 1; else printf "%.6e ", $9 * $12 / $4}
            END {if (bad) exit 3}' "$OUT/log.$law$sfx") || die "LIGGGHTS ran on more than 1 proc, or a block too short to time ($law)"
        n_lmp=$(echo "$lmp_rates" | wc -w)
        [ "$n_lmp" -eq "$REPEATS" ] || die "found $n_lmp timed LIGGGHTS blocks in $OUT/log.$law, expected $REPEATS"
        lmp_med=$(echo "$lmp_rates" | median)
        # thermo line at the end of the last block: step time atoms ke ncsum nwall
        lmp_state=$(awk '/^@@timed/ {t = 1} t && /^ *[0-9]+ +[0-9.e+-]+ +[0-9]+ / {last = $0} END {print last}' "$OUT/log.$law$sfx" |
            awk '{printf "%d %d", $5 / 2, $6}')
        atoms=$(awk '/^@@timed/ {t = 1} t && /^Loop time of/ {a = $12} END {print a}' "$OUT/log.$law$sfx")
        [ "$atoms" = "$BALLS" ] || die "LIGGGHTS ran $atoms atoms, expected $BALLS (lost balls?)"

        round_ratio=$(awk -v a="$bic_med" -v b="$lmp_med" 'BEGIN {printf "%.2f", a / b}')
        [ "$ROUNDS" -eq 1 ] || echo "  round $round: bic $(fmt "$bic_med"), LIGGGHTS $(fmt "$lmp_med"), ratio $round_ratio" | tee -a "$TABLE"
        all_bic+="$bic_rates " all_lmp+="$lmp_rates " round_ratios+="$round_ratio "
    done
    bic_rates=$all_bic lmp_rates=$all_lmp
    bic_med=$(echo "$bic_rates" | median)
    lmp_med=$(echo "$lmp_rates" | median)
    ratio=$(awk -v a="$bic_med" -v b="$lmp_med" 'BEGIN {printf "%.2f", a / b}')
    RATIO[$law]=$ratio
    {
        echo "law $law: dt = $dt s, settle $settle_s s at $dtsettle s, warm-up $warmup steps, $steps steps x $REPEATS blocks x $ROUNDS rounds, $BALLS balls, 1 core"
        printf "  %-9s median %s particle-steps/s  blocks:" bic "$(fmt "$bic_med")"
        for r in $bic_rates; do printf " %s" "$(fmt "$r")"; done
        printf "  (end: %s touching pairs, %s wall contacts)\n" ${bic_state:-- -}
        printf "  %-9s %s particle-steps/s (World::step alone, one more block, no recorder)\n" "bic eng." "$(fmt "${bic_engine:-0}")"
        printf "  %-9s median %s particle-steps/s  blocks:" LIGGGHTS "$(fmt "$lmp_med")"
        for r in $lmp_rates; do printf " %s" "$(fmt "$r")"; done
        printf "  (end: %s touching pairs, %s wall contacts)\n" ${lmp_state:-- -}
        echo "  ratio bic/LIGGGHTS = $ratio (median over all blocks; per round: ${round_ratios% })"
    } | tee -a "$TABLE"
done

echo "# bic $("$BIC" --version 2>/dev/null | awk '{print $2}'), LIGGGHTS ${LMP_VERSION:-?} ($LMP); logs in $OUT"
line=""
for law in $LAWS; do line+="ratio_$law=${RATIO[$law]} "; done
echo "${line% }" | tee "$OUT/ratios.txt"
