#!/usr/bin/env bash
# `make slurm-test`: a single-node SLURM cluster on this machine (Debian's
# slurmctld, slurmd and munge, installed when missing), then
#   1. tests/fixtures/slurm.yaml as a 4-task job array (`mbrl slurm
#      --submit`): its table must equal a single process's;
#   2. the same array again, one task cancelled mid-run (scancel) and
#      requeued: its table must equal the single process's, every job with
#      exactly its episodes (nothing lost, nothing duplicated).
# It stops the daemons it started, by their process ids. If they cannot
# start it says why and fails.
set -euo pipefail
BIN=${BIN:?BIN must name the mbrl binary}
CAT=tests/fixtures/slurm.yaml
ENTRY=slurm_test
EPISODES=6
fail() { echo "slurm-test: FAIL: $*" >&2; exit 1; }
say() { echo "slurm-test: $*"; }

if ! command -v slurmctld >/dev/null || ! command -v slurmd >/dev/null || ! command -v sbatch >/dev/null || ! command -v munged >/dev/null; then
  if [ "$(id -u)" = 0 ] && command -v apt-get >/dev/null; then
    say "installing slurmctld slurmd slurm-client munge (Debian)"
    { apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq slurmctld slurmd slurm-client munge; } >/dev/null \
      || fail "apt-get install slurmctld slurmd slurm-client munge failed"
  else
    fail "needs Debian's slurmctld, slurmd, slurm-client and munge; as root: apt-get install slurmctld slurmd slurm-client munge"
  fi
fi
[ "$(id -u)" = 0 ] || fail "runs the daemons as root (SlurmUser=root): run it as root"

WORK=$(mktemp -d /tmp/mbrl-slurm.XXXXXX)
chmod 700 "$WORK"
PIDFILES=("$WORK/slurmd.pid" "$WORK/slurmctld.pid" "$WORK/munge/munged.pid")
stop_daemons() {
  for f in "${PIDFILES[@]}"; do
    if [ -s "$f" ]; then kill "$(cat "$f")" 2>/dev/null || true; fi
  done
  sleep 1
  for f in "${PIDFILES[@]}"; do
    if [ -s "$f" ] && kill -0 "$(cat "$f")" 2>/dev/null; then kill -9 "$(cat "$f")" 2>/dev/null || true; fi
  done
}
trap stop_daemons EXIT
started=$SECONDS

# munge, on a key and socket of its own.
mkdir -m 700 "$WORK/munge"
dd if=/dev/urandom of="$WORK/munge/munge.key" bs=1024 count=1 status=none
chmod 400 "$WORK/munge/munge.key"
SOCKET="$WORK/munge/munge.socket"
munged --force --key-file="$WORK/munge/munge.key" --socket="$SOCKET" --pid-file="$WORK/munge/munged.pid" \
  --log-file="$WORK/munge/munged.log" --seed-file="$WORK/munge/munged.seed" \
  || fail "munged did not start: $(tail -3 "$WORK/munge/munged.log" 2>/dev/null)"

HOST=$(hostname -s)
CPUS=$(nproc)
MEM=$(( $(awk '/MemTotal/ {print $2}' /proc/meminfo) / 1024 - 1024 ))
mkdir -p "$WORK/state" "$WORK/spool"
cat > "$WORK/slurm.conf" <<CONF
ClusterName=mbrl-test
SlurmctldHost=$HOST(127.0.0.1)
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
AuthInfo=socket=$SOCKET
CredType=cred/munge
StateSaveLocation=$WORK/state
SlurmdSpoolDir=$WORK/spool
SlurmctldPidFile=$WORK/slurmctld.pid
SlurmdPidFile=$WORK/slurmd.pid
SlurmctldLogFile=$WORK/slurmctld.log
SlurmdLogFile=$WORK/slurmd.log
SlurmctldPort=16817
SlurmdPort=16818
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
MpiDefault=none
ReturnToService=2
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
JobCompType=jobcomp/none
SchedulerType=sched/backfill
NodeName=$HOST NodeAddr=127.0.0.1 CPUs=$CPUS RealMemory=$MEM State=UNKNOWN
PartitionName=test Nodes=$HOST Default=YES MaxTime=INFINITE State=UP
CONF
export SLURM_CONF="$WORK/slurm.conf"
slurmctld -f "$SLURM_CONF" || fail "slurmctld did not start: $(tail -5 "$WORK/slurmctld.log" 2>/dev/null)"
slurmd -f "$SLURM_CONF" || fail "slurmd did not start: $(tail -5 "$WORK/slurmd.log" 2>/dev/null)"
for _ in $(seq 60); do
  state=$(sinfo -h -o %T 2>/dev/null | head -1 || true)
  [ "$state" = idle ] && break
  sleep 0.5
done
[ "${state:-}" = idle ] || fail "the node is not idle after 30 s (state: ${state:-none}); slurmctld: $(tail -3 "$WORK/slurmctld.log"); slurmd: $(tail -3 "$WORK/slurmd.log")"
say "single-node cluster up in $((SECONDS - started)) s ($CPUS CPUs, $MEM MB)"

# What squeue lists of the given jobs (state per task), retried while
# squeue itself fails: on a loaded machine slurmctld can time out a query,
# and an empty answer from a failed query must not read as "all done".
queued() {
  local out
  for _ in $(seq 120); do
    if out=$(squeue -h -o '%i %T' -j "$(IFS=,; echo "$*")" 2>/dev/null); then
      printf '%s' "$out"
      return 0
    fi
    sleep 0.5
  done
  fail "squeue failed for 60 s: $(squeue -j "$(IFS=,; echo "$*")" 2>&1 | tail -2)"
}
# Waits until none of the given jobs is queued or running (timeout in s).
wait_jobs() {
  local timeout=$1; shift
  for _ in $(seq $((timeout * 2))); do
    [ -z "$(queued "$@")" ] && return 0
    sleep 0.5
  done
  fail "jobs $* still queued after $timeout s: $(squeue)"
}
# The task logs and the daemons' last lines, for a failure's message.
diagnose() {
  local logs=$1/$ENTRY/slurm/small/logs
  for f in "$logs"/*; do [ -f "$f" ] && { echo "== $f"; tail -5 "$f"; }; done
  echo "== slurmctld"; tail -15 "$WORK/slurmctld.log"
}
# Every job file holds exactly its episodes.
check_episodes() {
  local dir=$1/$ENTRY/jobs n=0
  for f in "$dir"/*.csv; do
    rows=$(( $(wc -l < "$f") - 1 ))
    [ "$rows" = "$EPISODES" ] || fail "$f holds $rows episodes, not $EPISODES"
    n=$((n + 1))
  done
  [ "$n" = 8 ] || fail "$dir holds $n job files, not 8"
}

# The combined file holds every job's episodes once, as the single
# process's does (wall-clock times aside): the last shard to merge, under
# the merge lock, has seen every other shard's jobs.
strip_wall() {
  awk -F, 'NR == 1 { for (i = 1; i <= NF; i++) if ($i == "wall_s") w = i }
           { out = ""; for (i = 1; i <= NF; i++) if (i != w) out = out (out == "" ? "" : ",") $i; print out }' "$1"
}
check_combined() {
  local f=$1/$ENTRY/episodes-small.csv
  [ -f "$f" ] || fail "no combined episode file $f"
  cmp <(strip_wall "$WORK/single/$ENTRY/episodes-small.csv") <(strip_wall "$f") \
    || fail "$f differs from the single process's combined file ($(( $(wc -l < "$f") - 1 )) episodes)"
}

# The reference: one process.
"$BIN" --results "$WORK/single" run "$CAT" --quiet
"$BIN" --results "$WORK/single" table "$CAT" > /dev/null

# 1. A 4-task array, then the dependent render-and-check job.
out=$("$BIN" --results "$WORK/array" slurm "$CAT" --shards 4 --cpus-per-task 1 --submit)
echo "$out"
ids=$(echo "$out" | sed -n 's/^submitted array job \([0-9]*\) .* and job \([0-9]*\) after it$/\1 \2/p')
[ -n "$ids" ] || fail "no job ids in: $out"
read -r array finish <<< "$ids"
wait_jobs 600 "$array" "$finish"
cmp "$WORK/single/$ENTRY/$ENTRY.md" "$WORK/array/$ENTRY/$ENTRY.md" \
  || fail "the array's table differs from the single process's (logs: $WORK/array/$ENTRY/slurm/small/logs)"
check_episodes "$WORK/array"
check_combined "$WORK/array"
grep -q "PASS\|FAIL\|unsupported\|no claims" "$WORK/array/$ENTRY/slurm/small/logs/${finish}_finish.out" 2>/dev/null \
  || [ -s "$WORK/array/$ENTRY/slurm/small/logs/${finish}_finish.out" ] \
  || fail "the finishing job left no log"
say "array of 4 tasks: table and combined episode file identical to the single process's ($((SECONDS - started)) s so far)"

# 2. Cancel a task mid-run, requeue it.
out=$("$BIN" --results "$WORK/requeue" slurm "$CAT" --shards 4 --cpus-per-task 1 --submit)
read -r array finish <<< "$(echo "$out" | sed -n 's/^submitted array job \([0-9]*\) .* and job \([0-9]*\) after it$/\1 \2/p')"
# Task 2 runs SMC jobs (positions 2 and 6): cancel it once it has stored an episode.
victim="${array}_2"
cancelled_mid_run=no
for _ in $(seq 1200); do
  if squeue -h -j "$victim" -o %T 2>/dev/null | grep -q RUNNING \
     && "$BIN" --results "$WORK/requeue" status "$CAT" | grep -Eq '^\| smc \| [a-z_]+ \| [0-9]+ \| [1-9]'; then
    cancelled_mid_run=yes
    break
  fi
  sleep 0.1
done
[ "$cancelled_mid_run" = yes ] || fail "task $victim never ran with a job half done: $(squeue)"
"$BIN" --results "$WORK/requeue" status "$CAT"
scancel "$victim"
for _ in $(seq 120); do [ -z "$(queued "$victim")" ] && break; sleep 0.5; done
[ -z "$(queued "$victim")" ] || fail "cancelled task $victim still queued after 60 s: $(squeue)"
# The cancelled runner must be gone before its shard runs again: one still
# alive holds its job's lock, and the requeued runner would leave that job
# to it (as it leaves any job another runner holds).
for _ in $(seq 120); do pgrep -f -- "$WORK/requeue.*--shard 2/4" >/dev/null || break; sleep 0.5; done
! pgrep -f -- "$WORK/requeue.*--shard 2/4" >/dev/null || fail "the cancelled task's runner still runs 60 s after scancel: $(pgrep -af -- "--shard 2/4")"
say "cancelled $victim mid-run; requeueing it"
rerun="$array"
if scontrol requeue "$victim" 2>/dev/null; then
  # slurmctld holds a requeued job back for a while (Reason=BeginTime, about
  # two minutes) before it may start again; as the cluster's administrator
  # the test lets it start now, which changes nothing of what it checks.
  scontrol update JobId="$victim" StartTime=now 2>/dev/null || say "could not move the requeued task's start time; waiting for slurmctld's delay"
  for _ in $(seq 60); do [ -n "$(queued "$victim")" ] && break; sleep 0.5; done
  [ -n "$(queued "$victim")" ] || fail "scontrol requeue $victim succeeded but the task is not queued: $(scontrol show job "$victim" 2>&1 | head -5)"
else
  say "scontrol requeue refused a cancelled task; resubmitting shard 2 (docs/cluster.md's way to resubmit a failure)"
  rerun=$(sbatch --parsable --array=2 "$WORK/requeue/$ENTRY/slurm/small/array.sbatch")
fi
wait_jobs 600 "$array" "$rerun"
scancel "$finish" 2>/dev/null || true
"$BIN" --results "$WORK/requeue" status "$CAT"
"$BIN" --results "$WORK/requeue" table "$CAT" > /dev/null
cmp "$WORK/single/$ENTRY/$ENTRY.md" "$WORK/requeue/$ENTRY/$ENTRY.md" \
  || fail "after the cancelled task's requeue the table differs from the single process's; $(diagnose "$WORK/requeue")"
check_episodes "$WORK/requeue"
check_combined "$WORK/requeue"
say "cancelled and requeued task: nothing lost or duplicated, table identical"
say "PASS in $((SECONDS - started)) s"
stop_daemons
trap - EXIT
rm -rf "$WORK"
