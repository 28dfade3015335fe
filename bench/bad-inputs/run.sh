#!/usr/bin/env bash
# A reproducible battery of bad inputs (issue 37) run on the release binary, as a new
# user would type them: every numeric flag of simulate, impact, predict and recommend
# at values outside its range, malformed conditions and adhesion CSVs, impossible and
# runaway settings, bad folders, broken pipes. Each case is classified:
#   refused   exit 2, and the error names the field (one of the case's tokens)
#   unnamed   exit 2, but the error does not name the field (a misleading message)
#   accepted  exit 0: the bad input was silently accepted (silently wrong)
#   panic     "panicked" in stderr, or killed by a signal other than SIGPIPE
#   hang      still running after the timeout ($TIMEOUT s)
# Usage: cargo build --release && bash bench/bad-inputs/run.sh [-v]   (from the repo root)
# -v lists every case with its outcome. Exit status 1 when any case is not "refused".
set -u
BIC=${BIC:-target/release/bic}
TIMEOUT=${TIMEOUT:-20}
VERBOSE=${1:-}
T=$(mktemp -d)
trap 'rm -rf "$T"' EXIT
declare -A N=([refused]=0 [unnamed]=0 [accepted]=0 [panic]=0 [hang]=0)
TRIED=0
BAD=()

# case TOKENS ARGS...: TOKENS are alternatives separated by '|' (any one named is enough).
case_() {
  local tokens=$1; shift
  TRIED=$((TRIED + 1))
  local out="$T/o$TRIED"; rm -rf "$out"
  local args=("${@//@OUT@/$out}")
  timeout "$TIMEOUT" "$BIC" "${args[@]}" >"$T/stdout" 2>"$T/stderr" </dev/null
  classify $? "$tokens" "${args[*]}"
}

# pipe_ CMD...: the output into `head -1`; quiet exit expected (no panic, no error).
pipe_() {
  TRIED=$((TRIED + 1))
  ( timeout "$TIMEOUT" "$BIC" "$@" 2>"$T/stderr" | head -1 >/dev/null; exit "${PIPESTATUS[0]}" )
  local rc=$?
  local o=refused
  if grep -q "panicked\|Broken pipe" "$T/stderr"; then o=panic; elif [ $rc = 124 ]; then o=hang; fi
  N[$o]=$((N[$o] + 1))
  [ "$o" = refused ] || BAD+=("$o: $* | head -1: $(head -c 300 "$T/stderr")")
  [ -n "$VERBOSE" ] && printf '%-8s %s | head -1\n' "$o" "$*"
}

classify() {
  local rc=$1 tokens=$2 what=$3 o
  if grep -q "panicked" "$T/stderr" || { [ "$rc" -gt 128 ] && [ "$rc" != 141 ] && [ "$rc" != 124 ]; }; then o=panic
  elif [ "$rc" = 124 ]; then o=hang
  elif [ "$rc" = 0 ]; then o=accepted
  else
    o=unnamed
    local IFS='|'
    for t in $tokens; do
      if grep -qiF -- "$t" "$T/stderr"; then o=refused; break; fi
    done
  fi
  N[$o]=$((N[$o] + 1))
  [ "$o" = refused ] || BAD+=("$o: bic $what: $(tr '\n' ' ' <"$T/stderr" | head -c 300)")
  [ -n "$VERBOSE" ] && printf '%-8s bic %s\n' "$o" "$what"
}

SHORT=(--time 0.05 --window 0.02 --out @OUT@)
# simulate: each numeric flag at values outside its range (flag tokens values...)
sim_flag() {
  local flag=$1 tokens=$2; shift 2
  local base=(--d 5 --balls 10)
  for v in "$@"; do
    case $flag in
      --d) case_ "$tokens" simulate --balls 10 "$flag" "$v" "${SHORT[@]}" ;;
      --ff|--mass-g) case_ "$tokens" simulate --d 5 "$flag" "$v" "${SHORT[@]}" ;;
      --balls) case_ "$tokens" simulate --d 5 "$flag" "$v" "${SHORT[@]}" ;;
      --time) case_ "$tokens" simulate "${base[@]}" "$flag" "$v" --out @OUT@ ;;
      *) case_ "$tokens" simulate "${base[@]}" "$flag" "$v" "${SHORT[@]}" ;;
    esac
  done
}
sim_flag --d "--d" -5 0 NaN inf 1e300 abc 45 1e-6 -0 1e-300
sim_flag --ff "--ff|infeasible" -0.1 0 NaN inf 19 1.5 abc 0.9 1e-12
sim_flag --balls "balls" -1 0 abc 1e300 2.5 100000000 400
sim_flag --mass-g "mass" -1 0 NaN inf abc 1e-9 1e9
sim_flag --chamber-radius-mm "chamber" -1 0 NaN inf abc 1
sim_flag --chamber-height-mm "chamber" -1 0 NaN inf abc 2
sim_flag --amplitude-mm "amplitude" -1 0 NaN inf abc 1e300
sim_flag --frequency-hz "frequency" -1 0 NaN inf abc 1e300
sim_flag --young-gpa "young" -1 0 NaN inf abc 1e30 1e-300
sim_flag --poisson "poisson" -1 0.5 NaN inf abc 2
sim_flag --density "density" -1 0 NaN inf abc 1e300 1e-300
sim_flag --e "restitution|--e" -1 0 NaN inf abc 1.5
sim_flag --mu "friction|--mu" -1 NaN inf abc
sim_flag --time "time|window" -1 0 NaN inf abc 1e12 0.1
sim_flag --window "window" -1 0 NaN inf abc 5
sim_flag --dt "dt" -1 0 NaN inf abc 0.01
sim_flag --steps-per-contact "steps" -1 0 0.5 NaN inf abc 1e12
sim_flag --settle-steps-per-contact "settle" -1 0 0.5 NaN inf abc
sim_flag --map-rings "rings" -1 0 abc
sim_flag --map-sectors "sectors" -1 0 abc
sim_flag --coverage-k "coverage" -1 0 abc
sim_flag --coverage-stress-mpa "coverage" -1 NaN inf abc
sim_flag --coverage-share "coverage" -1 0 1.5 NaN abc
sim_flag --max-steps "max-steps" -1 0 NaN abc
sim_flag --seed "seed" -1 abc 1.5
# simulate: impossible combinations
case_ "yield" simulate --d 5 --balls 10 --substrate zro2 --yield-stress-mpa 100 "${SHORT[@]}"
case_ "yield" simulate --d 5 --balls 10 --substrate zro2 --yield-pressure-mpa 300 "${SHORT[@]}"
case_ "yield|substrate" simulate --d 5 --balls 10 --yield-stress-mpa 100 "${SHORT[@]}"
case_ "yield" simulate --d 5 --balls 10 --substrate ti-cp2 --yield-stress-mpa -5 "${SHORT[@]}"
case_ "yield" simulate --d 5 --balls 10 --substrate ti-cp2 --yield-pressure-mpa NaN "${SHORT[@]}"
case_ "yield" simulate --d 5 --balls 10 --substrate ti-cp2 --yield-pressure-mpa 1e9 "${SHORT[@]}"
case_ "substrate" simulate --d 5 --balls 10 --substrate steel "${SHORT[@]}"
case_ "preset" simulate --d 5 --balls 10 --preset paper --law hertz "${SHORT[@]}"
case_ "law" simulate --d 5 --balls 10 --law thornton "${SHORT[@]}"
case_ "area" simulate --d 5 --balls 10 --area nope "${SHORT[@]}"
case_ "ff|balls|mass" simulate --d 5 "${SHORT[@]}"
case_ "ff|balls|mass" simulate --d 5 --ff 0.19 --balls 10 "${SHORT[@]}"
case_ "vtk-every" simulate --d 5 --balls 10 --vtk-every 0 "${SHORT[@]}"
case_ "max-steps|estimated" simulate --d 1 --ff 0.19 --time 50
case_ "max-steps|estimated" simulate --d 5 --balls 10 --steps-per-contact 1e6
case_ "checkpoint|resume|No such" simulate --resume "$T/none"
# impact
imp_flag() {
  local flag=$1 tokens=$2; shift 2
  for v in "$@"; do case_ "$tokens" impact "$flag" "$v"; done
}
imp_flag --d "--d" -5 0 NaN inf abc 1e300 1e-300
imp_flag --v "v =|--v" -3 0 NaN inf abc 1e6 1e300 1e-300
imp_flag --angle-deg "angle" -1 90 NaN inf abc
imp_flag --e "restitution|--e" -1 0 1.5 NaN abc
imp_flag --mu "friction|--mu" -1 NaN abc
imp_flag --dt "dt" -1 0 NaN abc
imp_flag --steps-per-contact "steps" 0 0.5 NaN abc
imp_flag --target "target" floor 1
case_ "yield" impact --substrate zro2 --yield-stress-mpa 100
case_ "yield" impact --substrate zro2 --yield-pressure-mpa 300
case_ "yield" impact --substrate ti-cp2 --yield-stress-mpa 0
case_ "yield" impact --substrate ti6al4v --yield-pressure-mpa 1e6
case_ "substrate" impact --target ball --substrate ti-cp2
case_ "angle" impact --target ball --angle-deg 30
case_ "dt|paper-dt" impact --dt 1e-7 --paper-dt
# predict and recommend
case_ "--d" predict --d -5 --balls 10
case_ "--d" predict --d NaN --balls 10
case_ "--d" predict --d abc --balls 10
case_ "--ff" predict --d 5 --ff 19
case_ "--balls|balls" predict --d 5 --balls 0
case_ "mass" predict --d 5 --mass-g -1
case_ "ff|balls|mass" predict --d 5
case_ "simulate" predict --d 5 --balls 10 --seed 3
case_ "simulate" predict --d 5 --balls 10 --time 0.1
case_ "time|max-steps|estimated" predict --d 5 --balls 20 --simulate --time 1e12
case_ "time|window" predict --d 5 --balls 20 --simulate --time -1
case_ "seed" predict --d 5 --balls 20 --simulate --seed abc
case_ "--d|design|outside|feasib|at most" predict --d 50 --balls 1
case_ "models|adhesion.json" predict --d 5 --balls 10 --models "$T/none"
case_ "sizes" recommend --sizes -1
case_ "sizes" recommend --sizes 0
case_ "sizes" recommend --sizes NaN
case_ "sizes" recommend --sizes abc
case_ "balls" recommend --min-balls 10 --max-balls 5
case_ "min-balls|balls" recommend --min-balls -1
case_ "top" recommend --top abc
# conditions CSVs through bic sweep
H=name,series,d_mm,balls,ff,vibration_s,window_s,steps_per_contact,settle_steps_per_contact,seed
csv_() {
  local tokens=$1 text=$2
  TRIED_FILE="$T/c$TRIED.csv"
  printf '%b' "$text" >"$TRIED_FILE"
  case_ "$tokens" sweep "$TRIED_FILE" --out @OUT@
}
csv_ "sead|seed" "${H/seed/sead}\nr,s,5,20,,0.05,0.02,,,1\n"
csv_ "vibraton_s|vibration_s" "${H/vibration_s/vibraton_s}\nr,s,5,20,,0.05,0.02,,,1\n"
csv_ "colour" "$H,colour\nr,s,5,20,,0.05,0.02,,,1,red\n"
csv_ "d_nm|d_mm" "${H/d_mm/d_nm}\nr,s,5,20,,0.05,0.02,,,1\n"
csv_ "SEED|seed" "${H/seed/SEED}\nr,s,5,20,,0.05,0.02,,,1\n"
csv_ "seed" "$H,seed\nr,s,5,20,,0.05,0.02,,,1,1\n"
csv_ "d_mm" "name,series,balls\nr,s,20\n"
csv_ "balls" "$H\nr,s,5,127,0.30,0.05,0.02,,,1\n"
csv_ "balls" "$H\nr,s,5,20,0.19,0.05,0.02,,,1\n"
for bad in "r,s,-5,20,,0.05,0.02,,,1:d_mm" "r,s,0,20,,0.05,0.02,,,1:d_mm" "r,s,abc,20,,0.05,0.02,,,1:d_mm" \
    "r,s,NaN,20,,0.05,0.02,,,1:d_mm" "r,s,5,0,,0.05,0.02,,,1:balls" "r,s,5,-3,,0.05,0.02,,,1:balls" \
    "r,s,5,2.5,,0.05,0.02,,,1:balls" "r,s,5,,19,0.05,0.02,,,1:ff" "r,s,5,,-0.1,0.05,0.02,,,1:ff" \
    "r,s,5,,,0.05,0.02,,,1:balls" "r,s,5,20,,0,0.02,,,1:vibration_s" "r,s,5,20,,-1,0.02,,,1:vibration_s" \
    "r,s,5,20,,0.05,0.2,,,1:window_s" "r,s,5,20,,0.05,0.02,0.5,,1:steps_per_contact" \
    "r,s,5,20,,0.05,0.02,,NaN,1:settle_steps_per_contact" "r,s,5,20,,0.05,0.02,,,-1:seed" \
    "r,s,5,20,,0.05,0.02,,,abc:seed" "r,s,5,20,,0.05,0.02,,:*|fields" ",s,5,20,,0.05,0.02,,,1:name" \
    "r,s,5,400,,0.05,0.02,,,1:balls|infeasible" "r,s,60,1,,0.05,0.02,,,1:d" "../x,s,5,20,,0.05,0.02,,,1:name" \
    "r,s,5,20,,1e12,0.02,,,1:vibration_s|estimated|max-steps"; do
  csv_ "${bad##*:}" "$H\n${bad%:*}\n"
done
csv_ "named" "$H\nr,s,5,20,,0.05,0.02,,,1\nr,s,7,10,,0.05,0.02,,,1\n"
csv_ "header" ""
case_ "rows" sweep data/conditions/paper_table2.csv --rows 99 --out @OUT@
case_ "rows" sweep data/conditions/paper_table2.csv --rows 5..2 --out @OUT@
case_ "rows" sweep data/conditions/paper_table2.csv --rows nope --out @OUT@
case_ "sha256|changed" sweep data/conditions/paper_table2.csv --conditions-sha256 abc --rows 0 --out @OUT@
case_ "No such|not found|conditions" sweep "$T/none.csv" --out @OUT@
case_ "sweep.json" sweep status "$T"
case_ "sweep.json|No such" sweep merge "$T/none"
# adhesion CSVs through bic fit
A=d_mm,ff,balls,amplitude_mm,frequency_hz,treatment_time_min,powder,substrate,adhesion_value,adhesion_unit,test_method,replicates,spread_sd,source,is_illustrative
ROW=5,,125,40,20,,HAp,Ti,14.6,MPa,tensile_pull_off_iso13779_4,,1,src,false
adh_() {
  printf '%b' "$2" >"$T/a$TRIED.csv"
  case_ "$1" fit --data "$T/a$TRIED.csv" --out-dir @OUT@
}
adh_ "d_m|d_mm" "${A/d_mm/d_m}\n$ROW\n"
adh_ "balls" "$A\n5,0.30,125,40,20,,HAp,Ti,14.6,MPa,tensile_pull_off_iso13779_4,,1,src,false\n"
adh_ "d_mm" "$A\n-5,,125,40,20,,HAp,Ti,14.6,MPa,tensile_pull_off_iso13779_4,,1,src,false\n"
adh_ "ff" "$A\n5,19,,40,20,,HAp,Ti,14.6,MPa,tensile_pull_off_iso13779_4,,1,src,false\n"
adh_ "adhesion_unit" "$A\n5,,125,40,20,,HAp,Ti,14.6,kPa,tensile_pull_off_iso13779_4,,1,src,false\n"
adh_ "test_method" "$A\n5,,125,40,20,,HAp,Ti,14.6,MPa,scratch,,1,src,false\n"
adh_ "adhesion_value" "$A\n5,,125,40,20,,HAp,Ti,NaN,MPa,tensile_pull_off_iso13779_4,,1,src,false\n"
adh_ "is_illustrative" "$A\n5,,125,40,20,,HAp,Ti,14.6,MPa,tensile_pull_off_iso13779_4,,1,src,maybe\n"
adh_ "amplitude_mm" "$A\n5,,125,0,20,,HAp,Ti,14.6,MPa,tensile_pull_off_iso13779_4,,1,src,false\n"
adh_ "header" ""
# report, status, trim: folders
case_ "root" report --root "$T"
case_ "root" report --root "$T" --card --d 5 --balls 125
case_ "summary.json" report --card --run "$T"
case_ "--d|--run" report --card
case_ "card" report --balls 5
case_ "No such|checkpoint" status "$T/none"
case_ "No such|checkpoint" trim "$T/none"
# broken pipes
pipe_ recommend
pipe_ impact --json
pipe_ recommend --json
pipe_ predict --d 5 --balls 125 --json

printf '\n| tried | refused, field named | unnamed (misleading) | silently accepted | panics | hangs |\n'
printf '| --- | --- | --- | --- | --- | --- |\n'
printf '| %d | %d | %d | %d | %d | %d |\n' "$TRIED" "${N[refused]}" "${N[unnamed]}" "${N[accepted]}" "${N[panic]}" "${N[hang]}"
for b in "${BAD[@]}"; do printf '  %s\n' "$b"; done
[ ${#BAD[@]} -eq 0 ]
