#!/usr/bin/env bash
# `bic sweep slurm` against a real Slurm (docs/scale-out.md): a single-node cluster on
# localhost, a 4-row array of tiny conditions, one task sent SIGUSR1 mid-run (it
# checkpoints, exits 75, the script requeues it, it resumes), then `bic sweep merge`; the
# merged summaries and every row's output files must equal a local `bic sweep` of the
# same rows byte for byte. Stops the daemons it started. Runs as root (installs
# slurm-wlm and munge from Debian, starts munged, slurmctld and slurmd); fails, never
# skips, when something is missing, printing the daemons' logs when they cannot start.
#   usage: tests/slurm/run.sh            (after cargo build --release; BIC=path overrides)
set -euo pipefail
cd "$(dirname "$0")/../.."
ROOT=$PWD
BIC=${BIC:-$ROOT/target/release/bic}
t_start=$(date +%s)
say() { echo "[slurm-test $(($(date +%s) - t_start)) s] $*"; }
T=""
dump_logs() {
  [ -n "$T" ] || return 0
  for f in "$T"/*.log "$T"/slurm/hertz/logs/*.out; do
    [ -f "$f" ] || continue
    echo "----- $f (last 60 lines)"
    tail -n 60 "$f"
  done
}
fail() {
  echo "FAIL: $*" >&2
  dump_logs >&2
  exit 1
}
[ "$(id -u)" = 0 ] || fail "run as root: the test installs slurm-wlm and munge and starts their daemons"
[ -x "$BIC" ] || fail "no bic binary at $BIC: run cargo build --release first (or set BIC)"

if ! command -v slurmctld >/dev/null || ! command -v slurmd >/dev/null || ! command -v munged >/dev/null \
  || ! command -v sbatch >/dev/null; then
  say "installing slurm-wlm and munge from Debian"
  export DEBIAN_FRONTEND=noninteractive
  apt-get update -qq || fail "apt-get update failed"
  apt-get install -y -qq --no-install-recommends slurm-wlm munge >/dev/null \
    || fail "apt-get install slurm-wlm munge failed"
fi
say "$(slurmctld -V), $(munged -V 2>&1 | head -n 1)"

T=$(mktemp -d /tmp/bic-slurm-test.XXXXXX)
chmod 711 "$T"
mkdir -p "$T/state" "$T/spool"
# The daemons run in the foreground of background jobs: their pids are ours to stop.
daemon_pids=()
stop_daemons() {
  local pid
  for pid in "${daemon_pids[@]}"; do kill "$pid" 2>/dev/null || true; done
  for pid in "${daemon_pids[@]}"; do
    for _ in $(seq 100); do kill -0 "$pid" 2>/dev/null || break; sleep 0.1; done
    kill -0 "$pid" 2>/dev/null && kill -9 "$pid" 2>/dev/null || true
    wait "$pid" 2>/dev/null || true
  done
  daemon_pids=()
}
trap 'stop_daemons' EXIT

# munge: a private daemon, key and socket.
dd if=/dev/urandom of="$T/munge.key" bs=1024 count=1 status=none
chmod 400 "$T/munge.key"
munged --foreground --force --socket="$T/munge.sock" --key-file="$T/munge.key" \
  --pid-file="$T/munged.pid" --log-file="$T/munged.log" --seed-file="$T/munged.seed" \
  >>"$T/munged.log" 2>&1 &
daemon_pids+=($!)
for _ in $(seq 50); do [ -S "$T/munge.sock" ] && break; sleep 0.1; done
kill -0 "${daemon_pids[0]}" 2>/dev/null || fail "munged did not start"
munge -S "$T/munge.sock" -n | unmunge -S "$T/munge.sock" >/dev/null || fail "munge does not work"

# Slurm: one node, this host, 2 cpus (or what it has), on ports of its own.
host=$(hostname -s)
cpus=$(nproc)
export SLURM_CONF="$T/slurm.conf"
cat >"$SLURM_CONF" <<EOF
ClusterName=bictest
SlurmctldHost=$host(127.0.0.1)
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
CredType=cred/munge
AuthInfo=socket=$T/munge.sock
SlurmctldPort=16817
SlurmdPort=16818
StateSaveLocation=$T/state
SlurmdSpoolDir=$T/spool
SlurmctldPidFile=$T/slurmctld.pid
SlurmdPidFile=$T/slurmd.pid
SlurmctldLogFile=$T/slurmctld.log
SlurmdLogFile=$T/slurmd.log
SlurmctldDebug=info
SlurmdDebug=info
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
JobCompType=jobcomp/none
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
SchedulerType=sched/backfill
SchedulerParameters=bf_interval=1
MinJobAge=600
ReturnToService=2
MpiDefault=none
SwitchType=switch/none
NodeName=$host NodeAddr=127.0.0.1 CPUs=$cpus RealMemory=1000 State=UNKNOWN
PartitionName=debug Nodes=$host Default=YES MaxTime=INFINITE State=UP
EOF
slurmctld -D >>"$T/slurmctld.log" 2>&1 &
daemon_pids+=($!)
slurmd -D >>"$T/slurmd.log" 2>&1 &
daemon_pids+=($!)
sleep 1
for pid in "${daemon_pids[@]}"; do
  kill -0 "$pid" 2>/dev/null || fail "a daemon exited at start (pid $pid)"
done
up=""
for _ in $(seq 60); do
  if sinfo -h -o %T 2>/dev/null | grep -qx idle; then up=1; break; fi
  sleep 0.5
done
[ -n "$up" ] || fail "the node did not come up (sinfo: $(sinfo 2>&1 | tr '\n' ' '))"
say "cluster up: $(sinfo -h -o '%P %a %D %T %N' | tr '\n' ' ')"

# Four tiny rows; row 1 runs a few seconds, long enough to be interrupted mid-run.
cat >"$T/tiny.csv" <<'EOF'
# bic's Slurm test: tiny rows (5 mm and 7 mm balls, two vibration cycles).
name,series,d_mm,balls,ff,vibration_s,window_s,steps_per_contact,settle_steps_per_contact,seed
t0,test,5,20,,0.1,0.05,,,1
t1,test,5,100,,0.6,0.3,,,1
t2,test,5,20,,0.1,0.05,,,2
t3,test,7,10,,0.1,0.05,,,1
EOF
"$BIC" sweep slurm "$T/tiny.csv" --out "$T/slurm" --time 00:10:00 --cpus-per-task 1 \
  --max-parallel 2 --partition debug >"$T/submit.txt" || fail "bic sweep slurm: $(cat "$T/submit.txt")"
cat "$T/submit.txt"
script="$T/slurm/hertz/sweep.sbatch"
for want in '--array=0-3%2' '--signal=USR1@120' '--requeue' '--time=00:10:00' '--cpus-per-task=1'; do
  grep -q -- "#SBATCH $want" "$script" || fail "$script lacks #SBATCH $want"
done
job=$(sbatch --parsable "$script") || fail "sbatch refused $script"
job=${job%%;*}
say "submitted job array $job"

state() { scontrol show job "$1" 2>/dev/null | grep -o 'JobState=[A-Z_]*' | head -n 1 | cut -d= -f2; }
log1="$T/slurm/hertz/logs/${job}_1.out"
# Row 1: wait until bic runs it, let it compute a moment, then SIGUSR1 (as --signal=USR1@120
# does 120 s before the time limit).
for _ in $(seq 240); do
  grep -q '\[t1\] running' "$log1" 2>/dev/null && break
  sleep 0.25
done
grep -q '\[t1\] running' "$log1" 2>/dev/null || fail "task 1 did not start running (state $(state "${job}_1"))"
sleep 1.5
scancel --signal=USR1 "${job}_1" || fail "scancel --signal=USR1 ${job}_1 failed"
say "sent SIGUSR1 to task ${job}_1"
requeued=""
for _ in $(seq 120); do
  if grep -q 'requeueing task 1' "$log1" 2>/dev/null && [ "$(state "${job}_1")" = PENDING ]; then
    requeued=1
    break
  fi
  sleep 0.25
done
[ -n "$requeued" ] || fail "task 1 was not requeued after SIGUSR1 (state $(state "${job}_1"))"
grep -q 'interrupted at' "$log1" || fail "task 1 did not checkpoint on SIGUSR1"
grep -q 'bic exited with status 75' "$log1" || fail "bic did not exit 75 on SIGUSR1"
[ -f "$T/slurm/hertz/.partial/t1/checkpoint.bin" ] || fail "no checkpoint of row 1 after SIGUSR1"
# Slurm holds a requeued job for about two minutes (BeginTime); release it, after a few
# seconds: slurmd refuses a relaunch in the same second as the requeue revoked the old
# launch's credential ("Job credential revoked").
sleep 3
scontrol update JobId="${job}_1" StartTime=now || fail "scontrol update StartTime=now failed"
say "task 1 checkpointed, exited 75 and was requeued; released"

# Wait for the whole array.
done_all=""
for _ in $(seq 480); do
  if [ -z "$(squeue -h -j "$job" 2>/dev/null)" ]; then done_all=1; break; fi
  sleep 0.25
done
[ -n "$done_all" ] || fail "the array did not finish within 2 minutes: $(squeue 2>&1 | tr '\n' ' ')"
for k in 0 1 2 3; do
  info=$(scontrol show job "${job}_$k")
  echo "$info" | grep -q 'JobState=COMPLETED' || fail "task $k: $(echo "$info" | grep -o 'JobState=[A-Z_]*')"
  echo "$info" | grep -q 'ExitCode=0:0' || fail "task $k: $(echo "$info" | grep -o 'ExitCode=[0-9:]*')"
done
scontrol show job "${job}_1" | grep -q 'Restarts=1' || fail "task 1 did not restart exactly once"
grep -q '\[t1\] resuming from checkpoint' "$log1" || fail "task 1 did not resume from its checkpoint"
say "array complete; task 1 resumed from its checkpoint"
"$BIC" sweep status "$T/slurm"

"$BIC" sweep merge "$T/slurm" || fail "bic sweep merge of the Slurm run failed"
# The same rows on this machine, one local sweep, merged the same way.
"$BIC" sweep "$T/tiny.csv" --out "$T/local" 2>"$T/local.log" || fail "local bic sweep failed: $(cat "$T/local.log")"
"$BIC" sweep merge "$T/local" || fail "bic sweep merge of the local run failed"
for f in merged.csv merged_summaries.json; do
  cmp "$T/slurm/hertz/$f" "$T/local/hertz/$f" || fail "$f differs between the Slurm array and the local sweep"
done
files=0
for k in t0 t1 t2 t3; do
  for f in "$T/local/hertz/$k"/*; do
    b=$(basename "$f")
    [ "$b" = summary.json ] && continue # compared in merged_summaries.json (no wall times)
    cmp "$f" "$T/slurm/hertz/$k/$b" || fail "$k/$b differs between the Slurm array and the local sweep"
    files=$((files + 1))
  done
done
[ "$files" -ge 24 ] || fail "only $files row files compared"
rows=$(grep -c "\"index\": " "$T/slurm/hertz/merged_summaries.json")
[ "$rows" = 4 ] || fail "merged_summaries.json has $rows rows, not 4"
say "PASS: merged summaries and $files row files of the Slurm array equal the local sweep byte for byte"
stop_daemons
trap - EXIT
rm -rf "$T"
say "daemons stopped; done in $(($(date +%s) - t_start)) s"
