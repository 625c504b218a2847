#!/usr/bin/env bash
# A one-node Slurm (munged + slurmctld + slurmd) from a plain shell: no systemd, no cgroups, no
# DNS, no accounting; everything under one state directory. For the `slurm` CTest tests
# (tests/slurm/) and for trying `wmrlab batch --executor slurm` on a laptop (docs/scale-out.md).
#   tests/slurm/slurm-local.sh start DIR   bring it up; prints the SLURM_CONF line to export
#   tests/slurm/slurm-local.sh stop DIR    stop the daemons by their pid files
#   tests/slurm/slurm-local.sh env DIR     print `export SLURM_CONF=...`
# Needs Debian's slurm-wlm slurmctld slurmd slurm-client munge (scripts/setup --slurm), run as root
# (slurmd starts the jobs as their users). Facts this follows are in issue 13 / docs/scale-out.md.
set -euo pipefail

command="${1:-}"
state="${2:-}"
if [ -z "$command" ] || [ -z "$state" ]; then
  echo "usage: $0 start|stop|env STATE_DIR" >&2
  exit 2
fi
mkdir -p "$state"
state="$(cd "$state" && pwd)"
conf="$state/slurm.conf"

stop_pid_file() {
  local file="$1" pid
  [ -f "$file" ] || return 0
  pid="$(cat "$file" 2>/dev/null || true)"
  if [ -n "$pid" ] && kill -0 "$pid" 2>/dev/null; then
    kill "$pid" 2>/dev/null || true
    for _ in $(seq 1 50); do kill -0 "$pid" 2>/dev/null || break; sleep 0.1; done
    kill -0 "$pid" 2>/dev/null && kill -9 "$pid" 2>/dev/null || true
  fi
  rm -f "$file"
}

free_port() {
  /usr/bin/python3 -c 'import socket; s = socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])'
}

case "$command" in
  env)
    echo "export SLURM_CONF=$conf"
    ;;
  stop)
    stop_pid_file "$state/slurmd.pid"
    stop_pid_file "$state/slurmctld.pid"
    stop_pid_file "$state/munge/munged.pid"
    ;;
  start)
    for tool in munged slurmctld slurmd sinfo; do
      command -v "$tool" >/dev/null 2>&1 || [ -x "/usr/sbin/$tool" ] || {
        echo "slurm-local: $tool not found (scripts/setup --slurm installs slurm-wlm slurmctld slurmd slurm-client munge)" >&2
        exit 3
      }
    done
    export PATH="$PATH:/usr/sbin"
    "$0" stop "$state"
    mkdir -p "$state/munge" "$state/ctld" "$state/spool" "$state/log"
    chmod 0755 "$state/munge"  # munged refuses a socket directory that others cannot search
    if [ ! -f "$state/munge/munge.key" ]; then
      dd if=/dev/urandom of="$state/munge/munge.key" bs=1024 count=1 status=none
      chmod 0400 "$state/munge/munge.key"
    fi
    munged --socket="$state/munge/munge.socket" --key-file="$state/munge/munge.key" \
      --pid-file="$state/munge/munged.pid" --log-file="$state/log/munged.log" \
      --seed-file="$state/munge/munged.seed" --force
    host="$(hostname -s)"
    cpus="$(nproc)"
    ctld_port="$(free_port)"
    slurmd_port="$(free_port)"
    while [ "$slurmd_port" = "$ctld_port" ]; do slurmd_port="$(free_port)"; done
    cat > "$conf" <<CONF
# Written by tests/slurm/slurm-local.sh: one node, no systemd, no cgroups, no accounting.
ClusterName=wmrlab-local
SlurmctldHost=$host(127.0.0.1)
SlurmctldPort=$ctld_port
SlurmdPort=$slurmd_port
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
CredType=cred/munge
AuthInfo=socket=$state/munge/munge.socket
StateSaveLocation=$state/ctld
SlurmdSpoolDir=$state/spool
SlurmctldPidFile=$state/slurmctld.pid
SlurmdPidFile=$state/slurmd.pid
SlurmctldLogFile=$state/log/slurmctld.log
SlurmdLogFile=$state/log/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
MailProg=/bin/true
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
SchedulerParameters=batch_sched_delay=0
ReturnToService=2
MaxArraySize=1001
MaxJobCount=10000
MinJobAge=30
KillWait=5
NodeName=$host NodeAddr=127.0.0.1 CPUs=$cpus State=UNKNOWN
PartitionName=local Nodes=ALL Default=YES MaxTime=INFINITE State=UP
CONF
    export SLURM_CONF="$conf"
    slurmctld -f "$conf" -c   # -c: no state from an earlier cluster in this directory
    slurmd -f "$conf"
    for _ in $(seq 1 100); do
      if sinfo -h -o '%T' 2>/dev/null | grep -qE '^idle'; then
        echo "export SLURM_CONF=$conf"
        exit 0
      fi
      sleep 0.1
    done
    echo "slurm-local: the node did not become idle within 10 s; logs in $state/log/" >&2
    sinfo >&2 || true
    tail -n 20 "$state/log/"*.log >&2 || true
    exit 1
    ;;
  *)
    echo "usage: $0 start|stop|env STATE_DIR" >&2
    exit 2
    ;;
esac
