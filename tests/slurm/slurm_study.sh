#!/bin/bash
# A real single-node SLURM in the test suite (issue 16): starts munged, slurmctld and slurmd
# of its own (private config, ports, sockets and state in a scratch folder; nothing of the
# machine's SLURM is touched), submits a reduced biaxial study (TASKS, an 80-disk sample, a
# small time step) as an sbatch array with a one-minute time limit and
# --signal=B:TERM@SIGNAL_AT, so that every task is stopped by the signal, checkpoints, requeues
# itself and resumes at least once, then checks that every task completed after at least one
# requeue and resume, and that its output and summary are those of an uninterrupted local run
# (tools/compare_runs.py, bit for bit but for the timings and the command line).
#
#   tests/slurm/slurm_study.sh TALUS_BINARY
#
# Exit status: 0 passed, 1 failed, 77 skipped (no SLURM or munge installed, or the daemons do
# not start here; the reason is printed).
set -euo pipefail

TALUS=$(realpath "${1:?usage: slurm_study.sh TALUS_BINARY}")
ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)
PY=/usr/bin/python3
TASKS=${TASKS:-0-1}
SIGNAL_AT=${SIGNAL_AT:-45}
EXTRA=${EXTRA:-solver.dt=1e-6 biaxial.average_steps=10000}

skip() {
  echo "slurm_study: SKIPPED: $*"
  exit 77
}
fail() {
  echo "slurm_study: FAILED: $*"
  exit 1
}
for b in munged slurmctld slurmd sbatch squeue scontrol sinfo; do
  command -v "$b" >/dev/null || [[ -x /usr/sbin/$b ]] || skip "$b not installed (tools/setup.sh installs slurm-wlm and munge)"
done
[[ $(id -u) == 0 ]] || skip "the private daemons need root here"
PATH=$PATH:/usr/sbin

work=$(mktemp -d /tmp/talus_slurm.XXXXXX)
chmod 700 "$work"
pids=()
cleanup() {
  if [[ -n ${SLURM_CONF:-} ]]; then scancel --quiet --full -u root 2>/dev/null || true; fi
  for p in "${pids[@]}"; do kill "$p" 2>/dev/null || true; done
  sleep 1
  for p in "${pids[@]}"; do kill -9 "$p" 2>/dev/null || true; done
  if [[ ${KEEP:-0} == 0 ]]; then rm -rf "$work"; else echo "slurm_study: kept $work"; fi
}
trap cleanup EXIT

# ---- munge and SLURM, private --------------------------------------------------------------
mkdir -p "$work"/{munge,state,spool,log,study}
dd if=/dev/urandom of="$work/munge/munge.key" bs=1024 count=1 status=none
chmod 400 "$work/munge/munge.key"
sock=$work/munge/munge.socket
munged --force --foreground --socket="$sock" --key-file="$work/munge/munge.key" \
  --log-file="$work/log/munged.log" --pid-file="$work/munge/munged.pid" \
  --seed-file="$work/munge/seed" >"$work/log/munged.out" 2>&1 &
pids+=($!)
host=$(hostname -s)
port=$((20000 + RANDOM % 20000))
export SLURM_CONF=$work/slurm.conf
cat >"$SLURM_CONF" <<EOF
ClusterName=talustest
SlurmctldHost=$host
SlurmctldPort=$port
SlurmdPort=$((port + 1))
AuthType=auth/munge
AuthInfo=socket=$sock
CredType=cred/munge
MpiDefault=none
ProctrackType=proctrack/linuxproc
ReturnToService=2
SlurmctldPidFile=$work/slurmctld.pid
SlurmdPidFile=$work/slurmd.pid
SlurmdSpoolDir=$work/spool
StateSaveLocation=$work/state
SlurmUser=root
SwitchType=switch/none
TaskPlugin=task/none
SchedulerType=sched/backfill
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
AccountingStorageType=accounting_storage/none
JobCompType=jobcomp/none
JobAcctGatherType=jobacct_gather/none
SlurmctldLogFile=$work/log/slurmctld.log
SlurmdLogFile=$work/log/slurmd.log
SlurmctldTimeout=30
SlurmdTimeout=30
InactiveLimit=0
KillWait=10
MinJobAge=600
NodeName=$host CPUs=$(nproc) State=UNKNOWN
PartitionName=test Nodes=$host Default=YES MaxTime=INFINITE State=UP
EOF
for _ in $(seq 50); do [[ -S $sock ]] && break; sleep 0.1; done
[[ -S $sock ]] || skip "munged does not start: $(tail -n 3 "$work/log/munged.log" 2>/dev/null)"
slurmctld -D -i -f "$SLURM_CONF" >"$work/log/slurmctld.out" 2>&1 &
pids+=($!)
slurmd -D -f "$SLURM_CONF" >"$work/log/slurmd.out" 2>&1 &
pids+=($!)
up=0
for _ in $(seq 60); do
  if sinfo -h -o '%T' 2>/dev/null | grep -qE '^(idle|mixed|allocated)'; then
    up=1
    break
  fi
  sleep 0.5
done
((up)) || skip "slurmctld/slurmd do not start: $(tail -n 3 "$work/log/slurmctld.log" "$work/log/slurmd.log" 2>/dev/null | tr '\n' ' ')"
echo "slurm_study: private SLURM up on $host:$port ($(sinfo -h -o '%c CPUs, %T'))"

# ---- the reduced study ---------------------------------------------------------------------
scene=$work/tiny.toml
cat >"$scene" <<EOF
[[materials]]
name = "grain"
[[materials]]
name = "wall"
[[laws]]
a = "grain"
b = "grain"
friction = 0.3
rolling_friction = 0.1
bond_strength = 1e6
[[laws]]
a = "grain"
b = "wall"
[sample]
file = "$work/tiny.sample.h5"
material = "grain"
wall_material = "wall"
count = 80
d_min = 1.0
d_max = 2.0
width = 10.0
seed = 5
[sample.relaxation]
dt = 1e-3
[biaxial]
# Long enough that no task ends before the signal (at 0.03 the p = 2e6 task of an idle machine
# ended at 26 s, 1 s before it: "no checkpoint-requeue-resume cycle").
pressure = 1e6
v_max = 2.0
ramp_time = 0.1
axial_strain = 0.06
average_steps = 50
confine_max_steps = 100000
[solver]
dt = 2e-4
tolerance = 1e-3
[output]
file = "biaxial.h5"
frame_every = 2000
observables_every = 10
progress_seconds = 10
EOF
(cd "$work" && "$TALUS" prepare "$scene" -q) || fail "talus prepare of the reduced sample"

# Up to 50 attempts: a slow build (AddressSanitizer: ~9 one-minute attempts per task) must
# not run out of them.
export SCENE=$scene TALUS MPIRUN="" EXTRA_SETS=$EXTRA CHECKPOINT_MINUTES=0 STUDY_MAX_REQUEUES=50
# The reference: the same tasks run locally, uninterrupted.
STUDY_DIR=$work/local "$ROOT/jobs/biaxial_study/run_local.sh" --tasks "$TASKS" >"$work/log/local.out" 2>&1 ||
  fail "the local runner: $(tail -n 5 "$work/log/local.out")"
t0=$(date +%s)
mkdir -p "$work/study/logs"
job=$(cd "$ROOT" && STUDY_DIR=$work/study sbatch --parsable --array="$TASKS" --time=1 \
  --signal=B:TERM@"$SIGNAL_AT" --requeue --output="$work/study/logs/%A_%a.out" \
  --chdir="$ROOT" jobs/biaxial_study/array.sbatch) || fail "sbatch"
job=${job%%;*}
echo "slurm_study: array job $job, tasks $TASKS, --time=1 --signal=B:TERM@$SIGNAL_AT"
# slurmctld holds a requeued job for about two minutes (Reason=BeginTime) before it may start
# again; the test lets it start at once, as a cluster would after that delay.
# The array has ended when squeue lists none of its tasks three polls in a row (6 s): a
# requeued task, or a controller busy on a loaded machine, can be missing from one answer
# (the full suite saw the array "end" with a task requeued and never resumed).
empty=0
while ((empty < 3)); do
  (($(date +%s) - t0 < 900)) || fail "the array did not finish in 15 minutes: $(squeue -j "$job")"
  if squeue -h -j "$job" 2>/dev/null | grep -q .; then empty=0; else empty=$((empty + 1)); fi
  for held in $(squeue -h -j "$job" -t PD -o '%i %r' 2>/dev/null | awk '$2 == "BeginTime" {print $1}'); do
    scontrol update JobId="$held" StartTime=now >/dev/null 2>&1 || true
  done
  sleep 2
done
echo "slurm_study: the array ended after $(($(date +%s) - t0)) s"

# ---- checks --------------------------------------------------------------------------------
STUDY_DIR=$work/study TASKS=$TASKS "$ROOT/jobs/biaxial_study/collect.sh" >"$work/log/collect.out" 2>&1 || true
status=0
ids=()
IFS=, read -r -a parts <<<"$TASKS"
for part in "${parts[@]}"; do
  if [[ $part =~ ^([0-9]+)-([0-9]+)$ ]]; then
    for ((t = BASH_REMATCH[1]; t <= BASH_REMATCH[2]; t++)); do ids+=("$t"); done
  else
    ids+=("$part")
  fi
done
for t in "${ids[@]}"; do
  log=$(find "$work/study/logs" -name "*_$t.out" | head -n 1)
  [[ -n $log ]] || { echo "task $t: no log"; status=1; continue; }
  requeues=$(grep -c "requeueing job" "$log" || true)
  resumes=$(grep -c "resumed from the checkpoint of step" "$log" || true)
  run_dir=$(grep -o 'run_dir=[^ ]*' "$log" | head -n 1 | cut -d= -f2)
  echo "task $t: $requeues requeue(s), $resumes resume(s), run folder ${run_dir#"$work"/}"
  ((requeues >= 1 && resumes >= 1)) || { echo "task $t: no checkpoint-requeue-resume cycle"; status=1; }
  local_dir=$work/local/${run_dir#"$work/study/"}
  [[ -f $run_dir/biaxial.h5 && -f $local_dir/biaxial.h5 ]] || { echo "task $t: output missing"; status=1; continue; }
  grep -q '"completed": true' "$run_dir/biaxial.summary.json" || { echo "task $t: not completed"; status=1; }
  "$PY" "$ROOT/tools/compare_runs.py" "$local_dir/biaxial.h5" "$run_dir/biaxial.h5" || status=1
  if ! diff <(grep -v '"command_line"' "$local_dir/biaxial.summary.json") \
    <(grep -v '"command_line"' "$run_dir/biaxial.summary.json") >/dev/null; then
    echo "task $t: the summaries differ"
    status=1
  fi
  [[ ! -e $run_dir/biaxial.checkpoint ]] || { echo "task $t: checkpoints left after completion"; status=1; }
done
# The collected study (collect.sh: the census and the Mohr-Coulomb fits) is the local one.
STUDY_DIR=$work/local TASKS=$TASKS "$ROOT/jobs/biaxial_study/collect.sh" >"$work/log/collect_local.out" 2>&1 || true
for f in mohr_coulomb.csv collect.csv; do
  if [[ ! -f $work/study/$f ]] || ! diff <(sed "s#$work/study#DIR#g" "$work/study/$f") \
    <(sed "s#$work/local#DIR#g" "$work/local/$f") >/dev/null; then
    echo "collected $f: missing or not the local runner's"
    status=1
  fi
done
if ((status != 0)); then
  echo "--- logs"
  tail -n 20 "$work"/study/logs/*.out "$work/log/collect.out"
  fail "see above"
fi
echo "slurm_study: passed"
