#!/usr/bin/env bash
# SLURM integration test of `ridgesim sweep --slurm`: a real single-node cluster (slurm-wlm and
# munge, started by hand as root without systemd, as /work/shared/SLURM-LOCAL.md records), the
# smoke plan submitted as a job array with sbatch, `ridgesim collect` on the store, and the merged
# table checked against a local run of the same plan (every case, equal up to the seconds column).
# Stops the daemons it started by PID. Exits non-zero on failure. A minute or two.
#
# Usage: scripts/slurm_integration.sh [path/to/ridgesim]   (default: target/release/ridgesim)
# Needs root (it installs packages and writes /etc/munge, /etc/slurm). SKIP_SLURM=1 skips it.
set -euo pipefail
cd "$(dirname "$0")/.."
if [[ "${SKIP_SLURM:-0}" == 1 ]]; then
    echo "slurm_integration: skipped (SKIP_SLURM=1)"
    exit 0
fi
if [[ $(id -u) -ne 0 ]]; then
    echo "slurm_integration: needs root (packages, /etc/munge, /etc/slurm)" >&2
    exit 1
fi
BIN=$(realpath "${1:-target/release/ridgesim}")
PLAN=examples/plans/smoke.toml
WORK=$(mktemp -d /tmp/ridgesim-slurm.XXXXXX)
chmod 755 "$WORK"
t0=$(date +%s)
log() { echo "slurm_integration [$(($(date +%s) - t0)) s]: $*"; }

# What this script started, stopped by PID at exit: slurmctld and slurmd (`scontrol shutdown`,
# then SIGTERM to any left), then munged if it was not running before.
SLURM_PIDS=()
MUNGE_PID=
stop() { # PID: SIGTERM unless gone, then wait for it to exit
    kill "$1" 2>/dev/null || true
    for _ in $(seq 50); do kill -0 "$1" 2>/dev/null || return 0; sleep 0.1; done
    echo "slurm_integration: PID $1 still running" >&2
}
cleanup() {
    local rc=$?
    if [[ ${#SLURM_PIDS[@]} -gt 0 ]]; then
        scontrol shutdown >/dev/null 2>&1 || true
        for pid in "${SLURM_PIDS[@]}"; do
            for _ in $(seq 30); do kill -0 "$pid" 2>/dev/null || break; sleep 0.1; done
            stop "$pid"
        done
    fi
    [[ -n "$MUNGE_PID" ]] && stop "$MUNGE_PID"
    if [[ $rc -ne 0 ]]; then
        echo "slurm_integration: FAILED (rc $rc); logs in $WORK" >&2
        tail -n 20 "$WORK"/*.log 2>/dev/null >&2 || true
    else
        rm -rf "$WORK"
    fi
    exit $rc
}
trap cleanup EXIT

# 1. Packages.
if ! command -v sbatch >/dev/null || ! command -v munged >/dev/null; then
    log "installing slurm-wlm and munge"
    export DEBIAN_FRONTEND=noninteractive
    apt-get update -qq >/dev/null
    apt-get install -y -qq --no-install-recommends slurm-wlm munge >/dev/null
fi

# 2. munge: a key, its directories, the daemon; a credential must round-trip.
mkdir -p /etc/munge /run/munge /var/lib/munge /var/log/munge
if [[ ! -s /etc/munge/munge.key ]]; then
    dd if=/dev/urandom of=/etc/munge/munge.key bs=1024 count=1 status=none
fi
chown munge:munge /etc/munge /etc/munge/munge.key /run/munge /var/lib/munge /var/log/munge
chmod 400 /etc/munge/munge.key
chmod 700 /etc/munge
if ! munge -n 2>/dev/null | unmunge >/dev/null 2>&1; then
    log "starting munged"
    munged --force
    for _ in $(seq 50); do [[ -s /run/munge/munged.pid ]] && break; sleep 0.1; done
    MUNGE_PID=$(cat /run/munge/munged.pid)
fi
munge -n | unmunge | grep -q "STATUS:.*Success" || { echo "munge does not work" >&2; exit 1; }

# 3. slurm.conf: this host as controller and the one node, no cgroups, no accounting.
HOST=$(hostname -s)
CPUS=$(nproc)
MEM=$(($(awk '/MemTotal/ {print int($2 / 1024)}' /proc/meminfo) * 8 / 10))
mkdir -p /etc/slurm "$WORK/state" "$WORK/spool"
cat >/etc/slurm/slurm.conf <<EOF
ClusterName=ridgesim
SlurmctldHost=$HOST
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
CredType=cred/munge
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
ReturnToService=2
SchedulerType=sched/backfill
StateSaveLocation=$WORK/state
SlurmdSpoolDir=$WORK/spool
SlurmctldPidFile=$WORK/slurmctld.pid
SlurmdPidFile=$WORK/slurmd.pid
SlurmctldLogFile=$WORK/slurmctld.log
SlurmdLogFile=$WORK/slurmd.log
SlurmctldPort=6817
SlurmdPort=6818
MpiDefault=none
JobCompType=jobcomp/none
AccountingStorageType=accounting_storage/none
JobAcctGatherType=jobacct_gather/none
NodeName=$HOST CPUs=$CPUS RealMemory=$MEM State=UNKNOWN
PartitionName=debug Nodes=$HOST Default=YES MaxTime=INFINITE State=UP
EOF

# 4. The daemons.
log "starting slurmctld and slurmd on $HOST ($CPUS CPUs)"
slurmctld -i
for _ in $(seq 100); do [[ -s "$WORK/slurmctld.pid" ]] && break; sleep 0.1; done
SLURM_PIDS+=("$(cat "$WORK/slurmctld.pid")")
for _ in $(seq 100); do scontrol ping 2>/dev/null | grep -q UP && break; sleep 0.2; done
slurmd
for _ in $(seq 100); do [[ -s "$WORK/slurmd.pid" ]] && break; sleep 0.1; done
SLURM_PIDS+=("$(cat "$WORK/slurmd.pid")")
for _ in $(seq 100); do sinfo -h -o %t 2>/dev/null | grep -qE "^idle|^mix|^alloc" && break; sleep 0.2; done
sinfo -h -o "%P %t %D %C" | sed 's/^/  sinfo: /'
sinfo -h -o %t | grep -qE "^idle|^mix|^alloc" || { echo "the node did not come up" >&2; exit 1; }

# 5. The smoke plan as a job array, one case per task.
STORE="$WORK/store"
"$BIN" sweep "$PLAN" --slurm --out "$STORE" --cpus 1 --time 10 --partition debug --quiet >"$WORK/job.sh"
sed 's/^/  job.sh: /' "$WORK/job.sh"
JOB=$(sbatch --parsable "$WORK/job.sh")
JOB=${JOB%%;*}
log "submitted job array $JOB"
for _ in $(seq 600); do
    [[ -z "$(squeue -h -j "$JOB" 2>/dev/null)" ]] && break
    sleep 0.5
done
[[ -z "$(squeue -h -j "$JOB" 2>/dev/null)" ]] || { echo "job $JOB still queued after 5 minutes" >&2; squeue >&2; exit 1; }
log "job array $JOB done"
for f in "$STORE"/logs/task_*.txt; do sed "s|^|  $(basename "$f"): |" "$f"; done

# 6. Merge, and compare with a local run (all columns but seconds).
"$BIN" collect "$STORE" --out "$WORK/slurm_table" --quiet
"$BIN" sweep "$PLAN" --out "$WORK/local" --threads 1 --quiet
"$BIN" collect "$WORK/local" --out "$WORK/local_table" --quiet
strip() { awk -F, '{ NF--; print }' OFS=, "$1"; } # drop the last column, seconds
CASES=$(($(wc -l <"$WORK/local_table.csv") - 1))
ROWS=$(($(wc -l <"$WORK/slurm_table.csv") - 1))
[[ $ROWS -eq $CASES && $CASES -ge 2 ]] || { echo "merged table has $ROWS rows, the plan $CASES cases" >&2; exit 1; }
if ! diff <(strip "$WORK/slurm_table.csv") <(strip "$WORK/local_table.csv"); then
    echo "the cluster's table differs from the local run's" >&2
    exit 1
fi
grep -q ",missing,\|,failed," "$WORK/slurm_table.csv" && { echo "cases missing or failed" >&2; exit 1; }
log "OK: $ROWS cases from the job array, table equal to the local run's (but seconds)"
rm -rf "$WORK/store/cases" "$WORK/local"
