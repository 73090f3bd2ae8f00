#!/usr/bin/env bash
# A single-node SLURM on loopback for tests: munged + slurmctld + slurmd, as root, everything
# (config, munge key, state, logs, sockets) in one folder, no cgroups, nothing in /etc touched.
#
#   scripts/slurm-local.sh start    # idempotent: reuses a running cluster with the same folder
#   scripts/slurm-local.sh env      # prints `export SLURM_CONF=...` for sbatch/squeue/sacct
#   scripts/slurm-local.sh stop     # stops the daemons it started and removes the folder
#
# Folder: $PORETRAP_SLURM_DIR, default /tmp/poretrap-slurm. Exit status 2 from `start` means
# this machine cannot run slurmd (not root, daemons missing, or slurmd refuses to start): the
# message says which, and tests skip on it.
set -euo pipefail

dir=${PORETRAP_SLURM_DIR:-/tmp/poretrap-slurm}
conf=$dir/slurm.conf
# Ports away from the standard 6817/6818 so a real SLURM on the machine is not disturbed.
ctld_port=${PORETRAP_SLURM_CTLD_PORT:-16817}
slurmd_port=${PORETRAP_SLURM_SLURMD_PORT:-16818}

log() { printf '[slurm-local] %s\n' "$*" >&2; }
cannot() { log "cannot run a local SLURM here: $*"; exit 2; }

pid_alive() { local pid; pid=$(cat "$1" 2>/dev/null) && kill -0 "$pid" 2>/dev/null; }

write_config() {
  mkdir -p "$dir"/{ctld,slurmd,log}
  chmod 700 "$dir"
  # CPUs=2: the brief's small test node (this machine has 2 cores); RealMemory unset (1 MB
  # default) so memory is not scheduled; select/cons_tres with CR_CPU schedules single CPUs,
  # so two one-CPU array tasks run side by side.
  cat >"$conf" <<EOF
# Written by poretrap scripts/slurm-local.sh: a throwaway single-node cluster on loopback.
ClusterName=poretrap-local
SlurmctldHost=localhost(127.0.0.1)
SlurmctldPort=$ctld_port
SlurmdPort=$slurmd_port
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
CredType=cred/munge
AuthInfo=socket=$dir/munge.socket
StateSaveLocation=$dir/ctld
SlurmdSpoolDir=$dir/slurmd
SlurmctldPidFile=$dir/slurmctld.pid
SlurmdPidFile=$dir/slurmd.pid
SlurmctldLogFile=$dir/log/slurmctld.log
SlurmdLogFile=$dir/log/slurmd.log
# No cgroups (containers rarely allow them): processes tracked through /proc, no task binding.
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
JobCompType=jobcomp/none
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
SchedulerType=sched/builtin
MpiDefault=none
ReturnToService=2
MailProg=/bin/true
SlurmdTimeout=30
InactiveLimit=0
KillWait=10
MinJobAge=300
NodeName=localhost NodeAddr=127.0.0.1 CPUs=2 State=UNKNOWN
PartitionName=local Nodes=localhost Default=YES MaxTime=INFINITE State=UP
EOF
}

start_munge() {
  if pid_alive "$dir/munged.pid"; then return; fi
  if [ ! -s "$dir/munge.key" ]; then
    # A key of our own (1024 random bits), never the system's /etc/munge/munge.key.
    dd if=/dev/urandom of="$dir/munge.key" bs=128 count=1 status=none
    chmod 400 "$dir/munge.key"
  fi
  munged --force --key-file="$dir/munge.key" --socket="$dir/munge.socket" \
    --pid-file="$dir/munged.pid" --log-file="$dir/log/munged.log" \
    --seed-file="$dir/munged.seed" ||
    cannot "munged did not start (see $dir/log/munged.log)"
}

wait_idle() {
  local i
  for i in $(seq 1 60); do
    if SLURM_CONF=$conf sinfo -h -N -o '%T' 2>/dev/null | grep -qE '^(idle|mixed|allocated)'; then
      return 0
    fi
    sleep 0.5
  done
  return 1
}

start() {
  [ "$(id -u)" = 0 ] || cannot "not root (slurmd runs jobs as any user only as root)"
  for c in munged slurmctld slurmd sbatch sinfo; do
    command -v "$c" >/dev/null || cannot "$c is not installed (Debian: munge slurmctld slurmd slurm-client)"
  done
  if pid_alive "$dir/slurmctld.pid" && pid_alive "$dir/slurmd.pid" && wait_idle; then
    log "already running ($dir)"
    return 0
  fi
  write_config
  start_munge
  if ! pid_alive "$dir/slurmctld.pid"; then
    # -i: ignore state left by an earlier run of this folder
    SLURM_CONF=$conf slurmctld -i || cannot "slurmctld did not start (see $dir/log/slurmctld.log)"
  fi
  if ! pid_alive "$dir/slurmd.pid"; then
    SLURM_CONF=$conf slurmd -N localhost || cannot "slurmd did not start (see $dir/log/slurmd.log)"
  fi
  if ! wait_idle; then
    tail -n 20 "$dir/log/slurmd.log" "$dir/log/slurmctld.log" >&2 || true
    cannot "the node did not come up idle within 30 s"
  fi
  log "running: SLURM_CONF=$conf (node localhost, 2 CPUs, partition local)"
}

stop_pid() {
  local file=$1 pid i
  # read once: the daemons remove their pid files as they exit
  pid=$(cat "$file" 2>/dev/null) || return 0
  kill "$pid" 2>/dev/null || return 0
  for i in $(seq 1 50); do
    kill -0 "$pid" 2>/dev/null || return 0
    sleep 0.1
  done
  kill -9 "$pid" 2>/dev/null || true
}

stop() {
  [ -d "$dir" ] || return 0
  if [ -f "$conf" ] && pid_alive "$dir/slurmctld.pid"; then
    SLURM_CONF=$conf scancel --quiet --user=root 2>/dev/null || true
  fi
  stop_pid "$dir/slurmd.pid"
  stop_pid "$dir/slurmctld.pid"
  stop_pid "$dir/munged.pid"
  rm -rf "$dir"
  log "stopped and removed $dir"
}

case "${1:-}" in
  start) start ;;
  stop) stop ;;
  env) echo "export SLURM_CONF=$conf" ;;
  *) echo "usage: $0 start|stop|env" >&2; exit 64 ;;
esac
