#!/usr/bin/env bash
# A real cluster for docs/sweeps.md's job array (issue 20): starts a single-node Slurm (slurmctld,
# slurmd, and munged for its authentication) on this machine, configured in a temporary folder,
# submits the job array of docs/sweeps.md (the script is taken from the page itself) for a small
# sweep, waits for it, merges the shards and checks that the merged results.csv equals the
# unsharded sweep's, byte for byte. The daemons are stopped and the folder removed on every exit;
# nothing is left running.
#
#   scripts/slurm_cluster_test.sh MAGLEV_BINARY
#
# Exit 0: passed; 1: failed; 77: skipped (ctest's SKIP_RETURN_CODE), with the reason on stdout,
# when Slurm or munge is not installed (`make deps` installs Debian's slurm-wlm and munge) or the
# daemons cannot start here (e.g. not root: slurmd must run as root to start jobs as their user).
set -uo pipefail

MAGLEV=${1:?usage: slurm_cluster_test.sh MAGLEV_BINARY}
MAGLEV=$(readlink -f "$MAGLEV")
ROOT=$(cd "$(dirname "$0")/.." && pwd)
SKIP=77

skip() { echo "SKIPPED: $*"; exit $SKIP; }
since() { awk -v a="$1" -v b="$(date +%s.%N)" 'BEGIN { printf "%.1f", b - a }'; }
for b in slurmctld slurmd munged sbatch squeue sinfo scontrol; do
  command -v "$b" >/dev/null 2>&1 || PATH=$PATH:/usr/sbin command -v "$b" >/dev/null 2>&1 ||
    skip "'$b' not found: Slurm and munge are not installed (make deps installs Debian's slurm-wlm and munge)"
done
export PATH=$PATH:/usr/sbin
[[ $(id -u) -eq 0 ]] || skip "not root: slurmd must run as root to start the jobs"

T=$(mktemp -d /tmp/maglev_slurm_XXXXXX)
chmod 700 "$T"
PIDS=()
cleanup() {
  # Stop slurmctld and slurmd (scontrol shutdown), then anything of ours still there, by pid.
  if [[ -f $T/slurm.conf ]]; then SLURM_CONF=$T/slurm.conf timeout 10 scontrol shutdown >/dev/null 2>&1; fi
  for f in "$T"/slurmctld.pid "$T"/slurmd.pid "$T"/munged.pid; do
    [[ -f $f ]] && PIDS+=("$(cat "$f")")
  done
  for p in "${PIDS[@]}"; do
    for _ in $(seq 50); do kill -0 "$p" 2>/dev/null || break; sleep 0.1; done
    kill -0 "$p" 2>/dev/null && kill -TERM "$p" 2>/dev/null
    for _ in $(seq 30); do kill -0 "$p" 2>/dev/null || break; sleep 0.1; done
    kill -0 "$p" 2>/dev/null && kill -KILL "$p" 2>/dev/null
  done
  local left=""
  for p in "${PIDS[@]}"; do kill -0 "$p" 2>/dev/null && left+=" $p"; done
  [[ -n $left ]] && echo "slurm test: processes still running:$left" >&2
  [[ ${KEEP_SLURM_DIR:-0} == 1 ]] || rm -rf "$T"
}
trap cleanup EXIT
fail() {
  echo "FAILED: $*" >&2
  for f in "$T"/*.log; do [[ -f $f ]] && { echo "--- $f" >&2; tail -n 20 "$f" >&2; }; done
  exit 1
}

# ---- munge: a fresh key and its own socket
dd if=/dev/urandom of="$T/munge.key" bs=1024 count=1 status=none
chmod 400 "$T/munge.key"
munged --key-file="$T/munge.key" --socket="$T/munge.sock" --pid-file="$T/munged.pid" \
  --log-file="$T/munged.log" --seed-file="$T/munged.seed" --force >/dev/null 2>&1 ||
  skip "munged does not start here: $(tail -n 3 "$T/munged.log" 2>/dev/null | tr '\n' ' ')"
for _ in $(seq 50); do [[ -S $T/munge.sock ]] && break; sleep 0.1; done
[[ -S $T/munge.sock ]] || skip "munged gave no socket"

# ---- slurm.conf: one node (this host, 2 CPUs as nproc says), one partition, no accounting,
# no cgroups; free TCP ports on the loopback.
port() {
  local p
  for _ in $(seq 100); do
    p=$((20000 + RANDOM % 20000))
    (exec 3<>"/dev/tcp/127.0.0.1/$p") 2>/dev/null || { echo "$p"; return; }
  done
  echo 0
}
HOST=$(hostname -s)
CPUS=$(nproc)
CTLD_PORT=$(port)
SLURMD_PORT=$(port)
[[ $SLURMD_PORT == "$CTLD_PORT" ]] && SLURMD_PORT=$((CTLD_PORT + 1))
mkdir -p "$T/state" "$T/spool"
cat >"$T/slurm.conf" <<EOF
ClusterName=maglevtest
SlurmctldHost=$HOST(127.0.0.1)
SlurmctldPort=$CTLD_PORT
SlurmdPort=$SLURMD_PORT
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
AuthInfo=socket=$T/munge.sock
CryptoType=crypto/munge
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
MpiDefault=none
SwitchType=switch/none
SchedulerType=sched/backfill
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
ReturnToService=2
PlugStackConfig=$T/plugstack.conf
NodeName=$HOST NodeAddr=127.0.0.1 CPUs=$CPUS State=UNKNOWN
PartitionName=maglev Nodes=$HOST Default=YES MaxTime=INFINITE State=UP
EOF
: >"$T/plugstack.conf"
export SLURM_CONF=$T/slurm.conf

T0=$(date +%s.%N)
slurmctld -f "$SLURM_CONF" >"$T/slurmctld.out" 2>&1 || skip "slurmctld does not start here: $(tail -n 3 "$T/slurmctld.log" 2>/dev/null | tr '\n' ' ')"
slurmd -f "$SLURM_CONF" >"$T/slurmd.out" 2>&1 || skip "slurmd does not start here: $(tail -n 3 "$T/slurmd.log" 2>/dev/null | tr '\n' ' ')"
state=""
for _ in $(seq 150); do
  state=$(sinfo -h -o %T 2>/dev/null | head -n 1)
  [[ $state == idle ]] && break
  sleep 0.2
done
[[ $state == idle ]] || skip "the node did not come up (state '$state'): $(tail -n 3 "$T/slurmd.log" 2>/dev/null | tr '\n' ' ')"
echo "slurm: slurmctld and slurmd up on $HOST (ports $CTLD_PORT, $SLURMD_PORT) in $(since "$T0") s"

# ---- the small sweep: 6 single-point runs of 2 s, in 3 shards
mkdir -p "$T/work/sweeps"
cat >"$T/work/sweeps/small.toml" <<EOF
name = "slurm_small"
base = "$ROOT/scenarios/single_point_pid_sine.toml"
set = ["sim.duration=2.5"]
[vary]
"controller.pidsat.kp" = [4000, 6000, 8000]
"track.speed" = [20.0, 40.0]
EOF
# docs/sweeps.md's job script, taken from the page: the first ```bash block after "A Slurm job
# array", with this test's sweep, array size, CPUs and binary put in.
awk '/A Slurm job array/ {f = 1} f && /^```bash/ {g = 1; next} g && /^```/ {exit} g' "$ROOT/docs/sweeps.md" >"$T/doc_job.sh"
grep -q '^#SBATCH --array=' "$T/doc_job.sh" || fail "no job array script found in docs/sweeps.md"
sed -e 's|^#SBATCH --array=.*|#SBATCH --array=1-3|' \
    -e 's|^#SBATCH --cpus-per-task=.*|#SBATCH --cpus-per-task=1|' \
    -e "s|build/bin/maglev|$MAGLEV|g" \
    -e 's|sweeps/paper_random_seeds.toml|sweeps/small.toml|g' \
    -e "s|^#SBATCH --job-name=.*|&\n#SBATCH --output=$T/work/slurm-%A_%a.out|" \
    "$T/doc_job.sh" >"$T/work/job.sh"

cd "$T/work" || fail "no work folder"
T_SUBMIT=$(date +%s.%N)
JOB=$(sbatch --parsable --wait job.sh) || fail "sbatch --wait: the job array failed (job '$JOB'): $(cat "$T"/work/slurm-*.out 2>/dev/null)"
echo "slurm: job array $JOB (tasks ${JOB}_1..${JOB}_3) finished in $(since "$T_SUBMIT") s"
for k in 1 2 3; do
  [[ -f out/seeds/shard-$k/results.csv ]] || fail "task $k wrote no out/seeds/shard-$k/results.csv"
  grep -q '"complete": true' "out/seeds/shard-$k/sweep.json" || fail "shard $k is not complete"
done

# The docs' merge line, then the unsharded sweep on this machine.
"$MAGLEV" merge out/seeds/shard-* --out out/seeds/all >/dev/null || fail "maglev merge failed"
"$MAGLEV" sweep sweeps/small.toml --out ref --quiet || fail "the unsharded sweep failed"
cmp -s out/seeds/all/results.csv ref/results.csv || {
  diff out/seeds/all/results.csv ref/results.csv >&2
  fail "the merged results.csv differs from the unsharded sweep's"
}
rows=$(($(wc -l <ref/results.csv) - 1))
echo "slurm: merged results.csv of 3 shards = the unsharded sweep's ($rows runs, byte for byte)"
echo "slurm: total $(since "$T0") s; stopping the daemons"
cd / || true
exit 0
