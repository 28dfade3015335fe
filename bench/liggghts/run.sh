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
#   MODE      steps (default): particle-steps per second at one dt, per law, as above;
#             time: hertz time to solution, VIB_S (default 0.25) s of vibration after
#             settling, bic at its defaults against LIGGGHTS at the paper's dt (DT_PAPER,
#             default 5.3e-7 s) and at 20 % of the Rayleigh time; also both codes at the
#             paper's dt, settling and vibration timed apart (section 4 below)
#   SETTLE_DT_FACTOR  (MODE=steps) bic bench settles at dt x this (default: its protocol's
#             settling step); LIGGGHTS settles at the step bic reports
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
MODE=${MODE:-steps}
VIB_S=${VIB_S:-0.25}
SETTLE_DT_FACTOR=${SETTLE_DT_FACTOR:-}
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
case "$MODE" in steps | time) ;; *) die "MODE=$MODE: allowed values are steps, time" ;; esac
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

# ---- 4. MODE=time: wall time per simulated second (hertz) ----
# Each round runs, alternately: bic `simulate` at its defaults; LIGGGHTS at the paper's
# dt and at 20 % of the Rayleigh time, each settling for bic's settling time at its own
# dt and then vibrating VIB_S; bic `simulate` with settling and vibration at the paper's
# dt (--settle-at-vibration-dt), for particle-steps per second per phase at one dt.
lmp_whole() { # tag dt settle_s -> "settle_rate vib_rate settle_wall vib_wall" (from the log)
    local tag=$1 dt=$2 settle=$3 steps
    steps=$(awk -v t="$VIB_S" -v dt="$dt" 'BEGIN {printf "%d", t / dt + 0.999999}')
    (cd "$OUT" && "${pin[@]}" "$LMP" -in "$HERE/in.vibrating_cylinder" -log "$OUT/log.$tag" -screen "$OUT/screen.$tag" -nocite \
        -var law hertz -var dt "$dt" -var dtsettle "$dt" -var settle "$settle" -var steps "$steps" -var warmup 0 \
        -var repeats 1 -var grid "$GRID" -var skin "$SKIN" -var kn 0 -var kt 0) >/dev/null ||
        { tail -20 "$OUT/screen.$tag" >&2; die "LIGGGHTS failed ($tag), see $OUT/log.$tag"; }
    awk '/^Loop time of/ {n++; r = $9 * $12 / $4; if (n == 1) {sr = r; sw = $4} else {vr = r; vw = $4}}
        END {if (n != 2) exit 3; printf "%.6e %.6e %.4f %.4f\n", sr, vr, sw, vw}' "$OUT/log.$tag" ||
        die "expected 2 runs (settle, vibration) in $OUT/log.$tag"
}
bic_whole() { # tag args... -> "settle_s settle_rate vib_rate settle_wall vib_wall steps_per_contact dt"
    local tag=$1
    shift
    "${pin[@]}" "$BIC" simulate --d "$D_MM" --balls "$BALLS" --law hertz --time "$VIB_S" --window "$VIB_S" \
        --seed "$SEED" --out "$OUT/$tag" "$@" >"$OUT/$tag.log" 2>&1 || { tail "$OUT/$tag.log" >&2; die "bic simulate failed ($tag)"; }
    python3 - "$OUT/$tag/summary.json" "$BALLS" <<'PY'
import json, sys
r = json.load(open(sys.argv[1]))["run"]
n = int(sys.argv[2])
st = r["stage_wall_s"]
s = st["settle"]
settle_wall = s["integrate_s"] + s["lists_s"] + s["pairs_s"] + s["assembly_s"]
vib_wall = r["wall_time_s"] - settle_wall
vib_steps = st["vibration"]["steps"]
print(r["settle_s"], s["steps"] * n / settle_wall, vib_steps * n / vib_wall, settle_wall, vib_wall,
      r["steps_per_contact"], r["dt_s"])
PY
}
if [ "$MODE" = time ]; then
    DT_PAPER=${DT_PAPER:-5.3e-7}
    # Rayleigh time pi R sqrt(rho / G) / (0.1631 nu + 0.8766), G = E / (2 (1 + nu))
    DT_RAYLEIGH=$(awk -v dmm="$D_MM" -v rho="$RHO" -v E="$YOUNG" -v nu="$POISSON" 'BEGIN {
        pi = atan2(0, -1); G = E / (2 * (1 + nu))
        printf "%.4e", 0.2 * pi * dmm * 5e-4 * sqrt(rho / G) / (0.1631 * nu + 0.8766) }')
    r_paper="" r_ray="" r_whole="" r_settle="" r_vib=""
    for round in $(seq 1 "$ROUNDS"); do
        read -r b_settle _ b_vrate b_sw b_vw b_spc b_dt < <(bic_whole "bic_default.r$round")
        read -r lp_sr lp_vr lp_sw lp_vw < <(lmp_whole "paper.r$round" "$DT_PAPER" "$b_settle")
        read -r lr_sr lr_vr lr_sw lr_vw < <(lmp_whole "rayleigh.r$round" "$DT_RAYLEIGH" "$b_settle")
        read -r bp_settle bp_srate bp_vrate bp_sw bp_vw _ _ < <(bic_whole "bic_paperdt.r$round" --dt "$DT_PAPER" --settle-at-vibration-dt)
        # LIGGGHTS settles for bic's settling time at the paper's dt ($bp_settle at that dt).
        read -r lq_sr lq_vr _ _ < <(lmp_whole "paper_settle.r$round" "$DT_PAPER" "$bp_settle")
        q=$(awk -v a="$lp_vw" -v b="$b_vw" 'BEGIN {printf "%.3f", a / b}')
        qr=$(awk -v a="$lr_vw" -v b="$b_vw" 'BEGIN {printf "%.3f", a / b}')
        qw=$(awk -v a="$lp_vw" -v c="$lp_sw" -v b="$b_vw" -v d="$b_sw" 'BEGIN {printf "%.3f", (a + c) / (b + d)}')
        qs=$(awk -v a="$bp_srate" -v b="$lq_sr" 'BEGIN {printf "%.3f", a / b}')
        qv=$(awk -v a="$bp_vrate" -v b="$lq_vr" 'BEGIN {printf "%.3f", a / b}')
        echo "  round $round: vibration wall s per simulated s: bic $(fmt "$(awk -v w="$b_vw" -v t="$VIB_S" 'BEGIN {print w / t}')") ($b_spc steps per contact, dt $b_dt s), LIGGGHTS paper dt $(fmt "$(awk -v w="$lp_vw" -v t="$VIB_S" 'BEGIN {print w / t}')"), LIGGGHTS 0.2 T_R $(fmt "$(awk -v w="$lr_vw" -v t="$VIB_S" 'BEGIN {print w / t}')"); ratios $q, $qr, whole run $qw; at the paper dt bic/LIGGGHTS particle-steps/s settling $qs, vibration $qv" | tee -a "$TABLE"
        r_paper+="$q " r_ray+="$qr " r_whole+="$qw " r_settle+="$qs " r_vib+="$qv "
    done
    {
        echo "time to solution, hertz, $BALLS balls of $D_MM mm, $VIB_S s of vibration after settling, 1 core, $ROUNDS rounds (medians):"
        echo "  LIGGGHTS (paper dt $DT_PAPER s) / bic (default) wall time per simulated second of vibration: $(echo "$r_paper" | median)  (rounds: ${r_paper% })"
        echo "  LIGGGHTS (0.2 T_R = $DT_RAYLEIGH s) / bic (default), same: $(echo "$r_ray" | median)  (rounds: ${r_ray% })"
        echo "  LIGGGHTS (paper dt) / bic (default), whole run incl. settling: $(echo "$r_whole" | median)  (rounds: ${r_whole% })"
        echo "  bic / LIGGGHTS particle-steps per second, both at the paper dt: settling $(echo "$r_settle" | median) (rounds: ${r_settle% }), vibration $(echo "$r_vib" | median) (rounds: ${r_vib% })"
    } | tee -a "$TABLE"
    echo "time_ratio_paper=$(echo "$r_paper" | median) time_ratio_rayleigh=$(echo "$r_ray" | median) steps_ratio_settle=$(echo "$r_settle" | median) steps_ratio_vibration=$(echo "$r_vib" | median)" | tee "$OUT/ratios.txt"
    exit 0
fi

for law in $LAWS; do
    case "$law" in hertz | linear) ;; *) die "law $law: allowed values are hertz, linear" ;; esac
    dt_var=DT_${law^^}
    dt_user=${!dt_var:-}
    all_bic="" all_lmp="" round_ratios="" settle_ratios=""
    for round in $(seq 1 "$ROUNDS"); do
        sfx=""
        [ "$ROUNDS" -eq 1 ] || sfx=".r$round"

        # ---- 3a. bic (settles untimed, vibrates one untimed block, times REPEATS blocks) ----
        bic_args=(bench --d "$D_MM" --balls "$BALLS" --law "$law" --repeats "$REPEATS" --threads 1 --json)
        [ -z "$STEPS" ] || bic_args+=(--steps "$STEPS")
        [ -z "$dt_user" ] || bic_args+=(--dt "$dt_user")
        [ -z "$SETTLE_DT_FACTOR" ] || bic_args+=(--settle-dt-factor "$SETTLE_DT_FACTOR")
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
        # settling: the first run of the log; bic's from its JSON (one whole run each)
        lmp_settle=$(awk '/^Loop time of/ {printf "%.6e", $9 * $12 / $4; exit}' "$OUT/log.$law$sfx")
        bic_settle=$(jnum settle_particle_steps_per_s)
        settle_ratios+="$(awk -v a="$bic_settle" -v b="$lmp_settle" 'BEGIN {printf "%.2f", a / b}') "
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
        echo "  settling ($settle_s s at $dtsettle s, timed whole): ratio bic/LIGGGHTS median $(echo "$settle_ratios" | median) (per round: ${settle_ratios% })"
    } | tee -a "$TABLE"
done

echo "# bic $("$BIC" --version 2>/dev/null | awk '{print $2}'), LIGGGHTS ${LMP_VERSION:-?} ($LMP); logs in $OUT"
line=""
for law in $LAWS; do line+="ratio_$law=${RATIO[$law]} "; done
echo "${line% }" | tee "$OUT/ratios.txt"
