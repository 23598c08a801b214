#!/usr/bin/env bash
# A real SLURM on this one machine, for the test of the batch path
# (../shared/notes/slurm-on-localhost.md): munge, slurmctld and slurmd as
# root, with state, spool, pid and log files in a scratch folder.
#   scripts/slurm-localhost.sh start DIR   -> prints the SLURM_CONF to export
#   scripts/slurm-localhost.sh stop DIR
set -euo pipefail
action=${1:?usage: slurm-localhost.sh start|stop DIR}
dir=$(mkdir -p "${2:?usage: slurm-localhost.sh start|stop DIR}" && cd "$2" && pwd)
host=$(hostname -s)
conf=$dir/slurm.conf

stop() {
  for p in "$dir"/slurmd.pid "$dir"/slurmctld.pid; do
    [ -f "$p" ] && kill "$(cat "$p")" 2>/dev/null || true
  done
  rm -f "$dir"/slurmd.pid "$dir"/slurmctld.pid
}

case $action in
start)
  [ "$(id -u)" -eq 0 ] || { echo "slurm-localhost.sh: needs root" >&2; exit 1; }
  command -v slurmctld >/dev/null || { echo "slurm-localhost.sh: install slurm-wlm munge" >&2; exit 1; }
  if ! munge -n 2>/dev/null | unmunge >/dev/null 2>&1; then
    mkdir -p /run/munge && chown munge:munge /run/munge
    munged --force
  fi
  munge -n | unmunge | grep -q "STATUS: *Success" || { echo "slurm-localhost.sh: munge does not work" >&2; exit 1; }
  mkdir -p "$dir/state" "$dir/spool"
  cat > "$conf" <<CONF
ClusterName=localhost
SlurmctldHost=$host
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
MpiDefault=none
JobAcctGatherType=jobacct_gather/none
ReturnToService=2
StateSaveLocation=$dir/state
SlurmdSpoolDir=$dir/spool
SlurmctldPidFile=$dir/slurmctld.pid
SlurmdPidFile=$dir/slurmd.pid
SlurmctldLogFile=$dir/slurmctld.log
SlurmdLogFile=$dir/slurmd.log
NodeName=$host CPUs=$(nproc) State=UNKNOWN
PartitionName=debug Nodes=$host Default=YES MaxTime=INFINITE State=UP
CONF
  stop
  SLURM_CONF=$conf slurmctld
  SLURM_CONF=$conf slurmd
  for _ in $(seq 1 60); do
    SLURM_CONF=$conf sinfo -h -o %T 2>/dev/null | grep -q idle && { echo "$conf"; exit 0; }
    sleep 0.5
  done
  echo "slurm-localhost.sh: the node did not become idle (see $dir/*.log)" >&2
  exit 1
  ;;
stop) stop ;;
*) echo "usage: slurm-localhost.sh start|stop DIR" >&2; exit 2 ;;
esac
