#!/usr/bin/env bash
# A real Slurm on this machine: a single-node cluster (munged with a private socket, slurmctld,
# slurmd) from a slurm.conf generated in the build folder, a small campaign submitted by
# scripts/mc-slurm.sh as a 4-task job array plus its afterok merge job, and the merged summary
# compared byte for byte with a local run of the same campaign. The daemons this test started
# are stopped by their pid files on every exit path (trap), and by a detached watchdog when the
# test or its parent is killed past the trap (SIGKILL). When Slurm cannot start, the test
# FAILS with the reason; it never skips.
#   slurm_array_test.sh TETHER_MC CAMPAIGN.toml WORK_PARENT
set -uo pipefail
MC=$(realpath "$1")
CAMPAIGN=$(realpath "$2")
PARENT=$(mkdir -p "$3" && realpath "$3")
SRC=$(cd "$(dirname "$0")/../.." && pwd)
fail() { echo "slurm test: FAIL: $*" >&2; exit 1; }

[[ $(id -u) -eq 0 ]] || fail "needs root to start slurmctld/slurmd/munged (no sudo here)"
for b in /usr/sbin/munged /usr/sbin/slurmctld /usr/sbin/slurmd sbatch squeue sinfo munge unmunge runuser; do
  command -v "$b" >/dev/null || fail "$b not found: install slurm-wlm and munge (scripts/setup.sh)"
done
[[ -r /etc/munge/munge.key ]] || fail "/etc/munge/munge.key missing (mungekey -c makes one)"
[[ -x $MC ]] || fail "tether-mc not built: $MC"

W="$PARENT/slurm-test-$$"
rm -rf "$W"
mkdir -p "$W"/{state,log,run,out}
# The sockets (munged's, slurmd's step sockets in the spool) live in a short /tmp folder: a deep
# build folder would push their paths past the 108 bytes AF_UNIX allows.
S=$(mktemp -d /tmp/tmc-slurm-XXXXXX) || fail "cannot create a folder in /tmp"
mkdir -p "$S"/{munge,spool}
chmod 0755 "$S"
chown munge:munge "$S/munge"
chmod 0755 "$S/munge"  # munged: the socket folder must be searchable by all

PIDFILES=("$W/run/slurmd.pid" "$W/run/slurmctld.pid" "$S/munge/munged.pid")
# Stops the daemon of each pid file, if that pid is still one of this test's daemons.
stop_by_pidfiles() {
  local f p
  for f in "$@"; do
    [[ -s $f ]] || continue
    p=$(cat "$f")
    [[ $p =~ ^[0-9]+$ ]] && grep -qxE 'munged|slurmctld|slurmd' "/proc/$p/comm" 2>/dev/null || continue
    kill "$p" 2>/dev/null
    for _ in $(seq 50); do kill -0 "$p" 2>/dev/null || break; sleep 0.1; done
    kill -9 "$p" 2>/dev/null
  done
}
cleanup() {
  local rc=$?
  [[ -n ${SLURM_CONF:-} ]] && timeout 10 scancel --quiet --full -u root >/dev/null 2>&1
  stop_by_pidfiles "${PIDFILES[@]}"
  if ((rc != 0)); then
    for l in "$W"/log/*.log "$S"/munge/munged.log "$W"/out/*.out; do
      [[ -f $l ]] && { echo "--- $l (tail)"; tail -n 15 "$l"; }
    done
  else
    rm -rf "$W"
  fi
  rm -rf "$S"
  exit $rc
}
trap cleanup EXIT
trap 'exit 1' INT TERM
# A test killed past its traps (SIGKILL, a killed ctest) must not leave its daemons running:
# a watchdog outside this shell's process tree (so a tree kill spares it) waits for this shell
# or its parent to end, then stops this shell (its trap cleans up) and, when that cleanup did
# not run to its end ($S, removed last, still there), stops the daemons itself.
( setsid bash -c "$(declare -f stop_by_pidfiles)"'
    main=$1 parent=$2 s=$3 conf=$4; shift 4
    while kill -0 "$main" 2>/dev/null && kill -0 "$parent" 2>/dev/null; do sleep 1; done
    if kill -0 "$main" 2>/dev/null; then
      kill -TERM "$main"
      for _ in $(seq 300); do kill -0 "$main" 2>/dev/null || break; sleep 0.1; done
    fi
    [[ -d $s ]] || exit 0
    [[ -f $conf ]] && SLURM_CONF=$conf timeout 10 scancel --quiet --full -u root
    stop_by_pidfiles "$@"
    rm -rf "$s"' slurm-test-watchdog "$$" "$PPID" "$S" "$W/slurm.conf" "${PIDFILES[@]}" \
    </dev/null >/dev/null 2>&1 & )

SOCK="$S/munge/munge.socket"
runuser -u munge -- /usr/sbin/munged --socket="$SOCK" --pid-file="$S/munge/munged.pid" \
  --log-file="$S/munge/munged.log" --seed-file="$S/munge/munged.seed" \
  || fail "munged did not start: $(tail -n 1 "$S/munge/munged.log" 2>/dev/null)"
munge --socket="$SOCK" -n | unmunge --socket="$SOCK" | grep -q 'STATUS: *Success' \
  || fail "munge credential round trip failed on $SOCK"

H=$(hostname -s)
cat > "$W/slurm.conf" <<CONF
ClusterName=tethermc
SlurmctldHost=$H
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
AuthInfo=socket=$SOCK
CredType=cred/munge
StateSaveLocation=$W/state
SlurmdSpoolDir=$S/spool
SlurmctldPidFile=$W/run/slurmctld.pid
SlurmdPidFile=$W/run/slurmd.pid
SlurmctldLogFile=$W/log/slurmctld.log
SlurmdLogFile=$W/log/slurmd.log
SlurmctldPort=16817
SlurmdPort=16818
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
SchedulerType=sched/backfill
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
ReturnToService=2
NodeName=$H CPUs=$(nproc) State=UNKNOWN
PartitionName=ci Nodes=$H Default=YES MaxTime=INFINITE State=UP
CONF
export SLURM_CONF="$W/slurm.conf"
/usr/sbin/slurmctld -f "$SLURM_CONF" || fail "slurmctld did not start (see $W/log/slurmctld.log)"
/usr/sbin/slurmd -f "$SLURM_CONF" || fail "slurmd did not start (see $W/log/slurmd.log)"
up=""
for _ in $(seq 100); do
  if timeout 5 sinfo -h -o '%T' 2>/dev/null | grep -qE '^(idle|mixed|allocated)'; then up=1; break; fi
  sleep 0.2
done
[[ -n $up ]] || fail "the node never became idle: $(timeout 5 sinfo -h 2>&1 | head -1)"

t0=$(date +%s.%N)
sub=$("$SRC/scripts/mc-slurm.sh" "$CAMPAIGN" --shards 4 --partition ci --out "$W/out" --tether-mc "$MC") \
  || fail "mc-slurm.sh failed: $sub"
echo "$sub"
done_=""
for _ in $(seq 600); do
  if q=$(timeout 5 squeue -h 2>/dev/null) && [[ -z $q ]]; then done_=1; break; fi
  sleep 0.2
done
[[ -n $done_ ]] || fail "jobs still queued or running after 120 s: $(timeout 5 squeue -h 2>&1 | head -3)"
t1=$(date +%s.%N)
for i in 0 1 2 3; do
  [[ -s $W/out/shard-$i/runs.jsonl ]] || fail "array task $i wrote no runs ($W/out/shard-$i)"
done
[[ -s $W/out/merged/summary.json ]] || fail "the merge job wrote no summary ($(cat "$W"/out/merge-*.out 2>/dev/null | tail -2))"

"$MC" run "$CAMPAIGN" --quiet --out "$W/local" >/dev/null || fail "the local run failed"
cmp "$W/local/summary.json" "$W/out/merged/summary.json" \
  || fail "merged summary differs from the local run's"
cmp "$W/local/runs.jsonl" "$W/out/merged/runs.jsonl" || fail "merged runs differ from the local run's"
n=$(python3 -c "import json,sys; print(json.load(open(sys.argv[1]))['runs'])" "$W/out/merged/summary.json")
printf 'slurm test: ok: 4-task array + afterok merge of %s runs in %.1f s; merged summary equals the local run byte for byte\n' \
  "$n" "$(python3 -c "print($t1 - $t0)")"
