#!/usr/bin/env bash
# A single-node Slurm on this machine, for the test suite (tests/it/slurm.rs).
#
#   single-node.sh install STATE_DIR  install slurm-wlm and munge (apt-get, as root) if
#                                     sbatch, slurmctld or munged is missing; .ci/run
#                                     does this as its own step, before the tests
#   single-node.sh up STATE_DIR       configure in STATE_DIR, start munged, slurmctld,
#                                     slurmd; print SLURM_CONF=... on success. Never
#                                     installs: `cargo test` does not run apt-get.
#   single-node.sh down STATE_DIR     stop the daemons this script started (by their pids)
#
# Exit status 3: Slurm is not installed or cannot be started here (the test then prints
# SKIPPED with the reason, or fails where BEAVER_REQUIRE_SLURM=1, as in .ci/run).
# Traffic stays on loopback: the node and the controller are 127.0.0.1.
set -euo pipefail
cmd=${1:?up|down}
state=$(realpath -m "${2:?state dir}")
mkdir -p "$state"
log() { echo "single-node.sh: $*" >&2; }

if [[ $cmd == down ]]; then
    for p in slurmd slurmctld munged; do
        if [[ -f $state/$p.pid ]]; then
            pid=$(cat "$state/$p.pid")
            kill "$pid" 2>/dev/null || true
            for _ in $(seq 50); do kill -0 "$pid" 2>/dev/null || break; sleep 0.1; done
            kill -9 "$pid" 2>/dev/null || true
            rm -f "$state/$p.pid"
        fi
    done
    exit 0
fi
[[ $cmd == up || $cmd == install ]] || { log "unknown command $cmd"; exit 2; }

have_slurm() { command -v sbatch >/dev/null && command -v slurmctld >/dev/null && command -v munged >/dev/null; }
if [[ $cmd == up ]] && ! have_slurm; then
    log "Slurm is not installed (single-node.sh install, as .ci/run does, installs it)"; exit 3
fi
if [[ $cmd == install ]]; then
    have_slurm && exit 0
    if [[ $(id -u) != 0 ]] || ! command -v apt-get >/dev/null; then
        log "Slurm is not installed and cannot be (needs root and apt-get)"; exit 3
    fi
    log "installing slurm-wlm and munge"
    if ! DEBIAN_FRONTEND=noninteractive apt-get install -y -q slurm-wlm munge >"$state/apt.log" 2>&1; then
        DEBIAN_FRONTEND=noninteractive apt-get update -q >>"$state/apt.log" 2>&1 || true
        DEBIAN_FRONTEND=noninteractive apt-get install -y -q slurm-wlm munge >>"$state/apt.log" 2>&1 \
            || { log "apt-get install failed (see $state/apt.log)"; exit 3; }
    fi
    exit 0
fi
[[ $(id -u) == 0 ]] || { log "the daemons need root here"; exit 3; }

# munge: as the munge user, its own socket directory.
if [[ ! -S /run/munge/munge.socket.2 ]] || ! munge -n </dev/null >/dev/null 2>&1; then
    mkdir -p /run/munge && chown munge:munge /run/munge && chmod 0755 /run/munge
    [[ -f /etc/munge/munge.key ]] || { mungekey --create 2>/dev/null || /usr/sbin/create-munge-key -f; }
    chown munge:munge /etc/munge/munge.key && chmod 0400 /etc/munge/munge.key
    runuser -u munge -- /usr/sbin/munged --pid-file=/run/munge/munged.pid
    for _ in $(seq 50); do [[ -S /run/munge/munge.socket.2 ]] && break; sleep 0.1; done
    cp /run/munge/munged.pid "$state/munged.pid"
fi
munge -n </dev/null | unmunge >/dev/null || { log "munge does not work"; exit 3; }

host=$(hostname -s)
cpus=$(nproc)
mkdir -p "$state/ctld" "$state/spool" "$state/log"
cat >"$state/slurm.conf" <<CONF
ClusterName=beaver-test
SlurmctldHost=$host(127.0.0.1)
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
StateSaveLocation=$state/ctld
SlurmdSpoolDir=$state/spool
SlurmctldPidFile=$state/slurmctld.pid
SlurmdPidFile=$state/slurmd.pid
SlurmctldLogFile=$state/log/slurmctld.log
SlurmdLogFile=$state/log/slurmd.log
SlurmctldPort=6817
SlurmdPort=6818
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
SchedulerType=sched/backfill
AccountingStorageType=accounting_storage/none
JobCompType=jobcomp/none
JobAcctGatherType=jobacct_gather/none
MpiDefault=none
ReturnToService=2
SlurmctldTimeout=30
SlurmdTimeout=30
InactiveLimit=0
MinJobAge=300
KillWait=5
Waittime=0
NodeName=$host NodeAddr=127.0.0.1 CPUs=$cpus State=UNKNOWN
PartitionName=debug Nodes=$host Default=YES MaxTime=INFINITE State=UP
CONF
export SLURM_CONF=$state/slurm.conf
/usr/sbin/slurmctld -f "$SLURM_CONF" || { log "slurmctld did not start (see $state/log)"; exit 3; }
/usr/sbin/slurmd -f "$SLURM_CONF" || { log "slurmd did not start (see $state/log)"; exit 3; }
for _ in $(seq 100); do
    if sinfo -h -o %t 2>/dev/null | grep -qE '^(idle|mix|alloc)'; then
        echo "SLURM_CONF=$SLURM_CONF"
        exit 0
    fi
    sleep 0.2
done
log "the node did not become idle: $(sinfo -h 2>&1 | head -3)"
exit 3
