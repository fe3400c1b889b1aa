#!/usr/bin/env bash
# Stops the one-node Slurm of .ci/slurm_up.sh (slurmd, slurmctld by their pid files; munged by its
# pid file) and removes its folder.
set -uo pipefail
F1OPE_SLURM_DIR="${F1OPE_SLURM_DIR:-/tmp/f1ope-slurm}"
for d in slurmd slurmctld; do
  f="$F1OPE_SLURM_DIR/run/$d.pid"
  if [ -f "$f" ]; then kill "$(cat "$f")" 2>/dev/null || true; fi
done
for f in /run/munge/munged.pid /var/run/munge/munged.pid; do
  if [ -f "$f" ]; then kill "$(cat "$f")" 2>/dev/null || true; break; fi
done
sleep 1
rm -rf "$F1OPE_SLURM_DIR"
echo "slurm_down: stopped" >&2
