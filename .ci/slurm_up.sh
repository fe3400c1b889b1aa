#!/usr/bin/env bash
# Starts a one-node Slurm for the Slurm tests (docs/cluster.md, "CI"): installs Debian's slurm-wlm
# and munge when missing, writes a configuration for this machine (no cgroups:
# proctrack/linuxproc, task/none; all its CPUs; state, spool, logs and pid files under
# $F1OPE_SLURM_DIR), starts munged, slurmctld and slurmd and waits until the node is idle.
# Exit 0 and prints `export ...` lines (SLURM_CONF) when the cluster is up; exit 1 with a message
# otherwise (the tests then skip). Stop it with .ci/slurm_down.sh.
set -uo pipefail
F1OPE_SLURM_DIR="${F1OPE_SLURM_DIR:-/tmp/f1ope-slurm}"
say() { echo "slurm_up: $*" >&2; }
sudo=""; [ "$(id -u)" -ne 0 ] && sudo="sudo"
if ! command -v slurmctld >/dev/null 2>&1 || ! command -v munged >/dev/null 2>&1; then
  say "installing slurm-wlm and munge"
  $sudo apt-get update -qq >/dev/null 2>&1
  DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -qq --no-install-recommends slurm-wlm munge >/dev/null 2>&1 ||
    { say "cannot install slurm-wlm / munge"; exit 1; }
fi
[ "$(id -u)" -eq 0 ] || { say "needs root (slurmd runs as root here)"; exit 1; }
mkdir -p "$F1OPE_SLURM_DIR"/{state,spool,log,run}
# munge: a key owned by munge (mode 400), /run/munge owned by munge, munged as the munge user.
if ! munge -n 2>/dev/null | unmunge >/dev/null 2>&1; then
  [ -f /etc/munge/munge.key ] || /usr/sbin/mungekey --create >/dev/null 2>&1 || { say "mungekey failed"; exit 1; }
  chown munge:munge /etc/munge/munge.key && chmod 400 /etc/munge/munge.key
  mkdir -p /run/munge /var/log/munge /var/lib/munge && chown munge:munge /run/munge /var/log/munge /var/lib/munge
  su -s /bin/sh munge -c /usr/sbin/munged || { say "munged does not start"; exit 1; }
  sleep 1
  munge -n | unmunge >/dev/null 2>&1 || { say "munge does not authenticate"; exit 1; }
fi
host="$(hostname -s)"
conf="$F1OPE_SLURM_DIR/slurm.conf"
cat > "$conf" <<CONF
ClusterName=f1ope-ci
SlurmctldHost=$host
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
ReturnToService=2
SchedulerParameters=sched_interval=2
MinJobAge=600
StateSaveLocation=$F1OPE_SLURM_DIR/state
SlurmdSpoolDir=$F1OPE_SLURM_DIR/spool
SlurmctldLogFile=$F1OPE_SLURM_DIR/log/slurmctld.log
SlurmdLogFile=$F1OPE_SLURM_DIR/log/slurmd.log
SlurmctldPidFile=$F1OPE_SLURM_DIR/run/slurmctld.pid
SlurmdPidFile=$F1OPE_SLURM_DIR/run/slurmd.pid
NodeName=$host CPUs=$(nproc) RealMemory=2000 State=UNKNOWN
PartitionName=ci Nodes=$host Default=YES MaxTime=INFINITE State=UP
CONF
export SLURM_CONF="$conf"
/usr/sbin/slurmctld -f "$conf" || { say "slurmctld does not start (see $F1OPE_SLURM_DIR/log)"; exit 1; }
/usr/sbin/slurmd -f "$conf" || { say "slurmd does not start (see $F1OPE_SLURM_DIR/log)"; exit 1; }
for _ in $(seq 1 30); do
  state="$(sinfo -h -N -o '%T' 2>/dev/null | head -1)"
  if [ "$state" = "idle" ]; then
    say "one-node cluster up ($host, $(nproc) CPUs, SLURM_CONF=$conf)"
    echo "export SLURM_CONF=$conf"
    exit 0
  fi
  sleep 1
done
say "the node did not become idle (state '${state:-none}'; see $F1OPE_SLURM_DIR/log)"
exit 1
