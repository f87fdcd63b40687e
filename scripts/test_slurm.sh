#!/usr/bin/env bash
# A sweep on a real one-node Slurm cluster: installs Debian's slurm-wlm and munge if missing,
# starts munged, slurmctld and slurmd on localhost (configured here, in a temporary folder),
# runs a 12-configuration sweep as an array of 4 tasks plus the merge (`catoptric sweep --slurm`),
# and checks the merged result equals the same sweep in one process (every field but timings);
# then cancels one task mid-run, re-submits its shard alone, merges and checks again. Stops the
# daemons it started.
# Usage: scripts/test_slurm.sh path/to/catoptric
set -euo pipefail
bin=$(realpath "$1")
root=$(cd "$(dirname "$0")/.." && pwd)
if ! command -v slurmctld > /dev/null || ! command -v munged > /dev/null; then
  apt-get update -qq
  DEBIAN_FRONTEND=noninteractive apt-get install -y -qq slurm-wlm munge > /dev/null
fi
t=$(mktemp -d)
pids=()
cleanup() {
  for p in "${pids[@]}"; do kill "$p" 2> /dev/null || true; done
  sleep 1
  for p in "${pids[@]}"; do kill -9 "$p" 2> /dev/null || true; done
  rm -rf "$t"
}
trap cleanup EXIT
fail() { echo "FAIL: $*" >&2; for f in "$t"/*.log; do echo "== $f" >&2; tail -20 "$f" >&2; done; exit 1; }

# munge: a key of our own and a socket in the temporary folder.
mkdir -p "$t/munge" && chmod 700 "$t/munge"
dd if=/dev/urandom bs=1 count=1024 of="$t/munge/munge.key" status=none
chmod 400 "$t/munge/munge.key"
munged --foreground --force --socket="$t/munge/munge.socket" --key-file="$t/munge/munge.key" \
  --pid-file="$t/munge/munged.pid" --log-file="$t/munged.log" --seed-file="$t/munge/seed" &
pids+=($!)

host=$(hostname -s)
mkdir -p "$t/state" "$t/spool"
cat > "$t/slurm.conf" <<CONF
ClusterName=catoptric-ci
SlurmctldHost=$host(127.0.0.1)
SlurmctldPort=16817
SlurmdPort=16818
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
AuthInfo=socket=$t/munge/munge.socket
CredType=cred/munge
StateSaveLocation=$t/state
SlurmdSpoolDir=$t/spool
SlurmctldPidFile=$t/slurmctld.pid
SlurmdPidFile=$t/slurmd.pid
SlurmctldLogFile=$t/slurmctld.log
SlurmdLogFile=$t/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
JobCompType=jobcomp/none
MpiDefault=none
SchedulerType=sched/backfill
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
SlurmdParameters=config_overrides
ReturnToService=2
SlurmctldTimeout=30
SlurmdTimeout=30
NodeName=$host NodeAddr=127.0.0.1 CPUs=2 State=UNKNOWN
PartitionName=ci Nodes=$host Default=YES MaxTime=INFINITE State=UP
CONF
export SLURM_CONF="$t/slurm.conf"
sleep 1
slurmctld -D -i -f "$SLURM_CONF" > "$t/slurmctld.out.log" 2>&1 &
pids+=($!)
slurmd -D -f "$SLURM_CONF" > "$t/slurmd.out.log" 2>&1 &
pids+=($!)
for _ in $(seq 60); do
  state=$(sinfo -h -o %T 2> /dev/null || true)
  [ "$state" = idle ] && break
  sleep 1
done
[ "$state" = idle ] || fail "the node did not come up (state '$state')"
echo "slurm: one node ($host) idle"

scene="$root/scenes/toy_room.toml"
sweep=(--tessellation 2,3,4 --cpvv-refresh 0,4 --occlusion painter,exact --frames 2 --repeats 3)
# Waits (at most $2 s) until no job of ours is queued or running.
wait_idle() {
  for _ in $(seq $(($1 * 5))); do
    [ -z "$(squeue -h -o %i)" ] && return 0
    sleep 0.2
  done
  squeue >&2
  fail "jobs still queued after $1 s"
}
# Every field but the timings.
same() {
  python3 - "$1" "$2" <<'PY'
import csv, sys
def rows(p):
    with open(p) as f:
        r = list(csv.DictReader(f))
    keep = [k for k in r[0] if not any(t in k for t in ("_ms", "time", "fps", "speedup", "threads"))]
    return keep, sorted((tuple(row[k] for k in keep) for row in r))
ka, a = rows(sys.argv[1]); kb, b = rows(sys.argv[2])
if ka != kb or a != b:
    print("differ:", sys.argv[1], sys.argv[2]); sys.exit(1)
print(f"{len(a)} rows equal on {len(ka)} fields (timings aside)")
PY
}

start=$(date +%s%N)
"$bin" sweep "$scene" "${sweep[@]}" --out "$t/single" > /dev/null
single_ms=$((($(date +%s%N) - start) / 1000000))

"$bin" sweep "$scene" "${sweep[@]}" --out "$t/array" --slurm "$t/job" --tasks 4
start=$(date +%s%N)
bash "$t/job/submit.sh"
wait_idle 600
array_ms=$((($(date +%s%N) - start) / 1000000))
[ -s "$t/array/sweep.csv" ] || fail "the merge wrote no sweep.csv"
same "$t/single/sweep.csv" "$t/array/sweep.csv" || fail "array result differs from one process"
echo "wall time: one process $single_ms ms, array of 4 tasks + merge $array_ms ms"

# Again, with one task cancelled mid-run: its shard is re-run alone, then merged.
rm -rf "$t/array"
bash "$t/job/submit.sh"
victim=""
for _ in $(seq 300); do
  victim=$(squeue -h -t R -n catoptric-sweep -o %i | head -1)
  [ -n "$victim" ] && break
  sleep 0.2
done
[ -n "$victim" ] || fail "no array task started"
shard=${victim##*_}
file="$t/array/sweep.shard-$shard-of-4.csv"
# Cancelled after its first row, before its last (3 configurations a shard).
for _ in $(seq 600); do
  [ -f "$file" ] && [ "$(wc -l < "$file")" -ge 2 ] && break
  sleep 0.05
done
scancel "$victim"
sleep 1
done_rows=$(($(wc -l < "$file") - 1))
[ "$done_rows" -lt 3 ] || fail "task $victim finished before it could be cancelled"
echo "cancelled $victim after $done_rows of its 3 configurations"
# The merge depends on every task (afterok): it can never run now.
for _ in $(seq 600); do
  [ -z "$(squeue -h -n catoptric-sweep -o %i)" ] && break
  sleep 1
done
scancel -n catoptric-sweep-merge || true
wait_idle 60
"$bin" sweep "$scene" --merge --out "$t/array" > /dev/null 2>&1 && fail "merge accepted a missing shard"
jid=$(sbatch --parsable --array="$shard" "$t/job/sweep.sbatch")
sbatch --parsable --dependency=afterok:"${jid%%;*}" "$t/job/merge.sbatch" > /dev/null
wait_idle 600
same "$t/single/sweep.csv" "$t/array/sweep.csv" || fail "result after the re-run differs"
echo "slurm: array, cancel and re-run of shard $shard give the one-process result"
