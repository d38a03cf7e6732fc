#!/usr/bin/env bash
# EXPERIMENT SCRIPT (issue #10, not project code): the must-show runs through the commands only,
# for the IMU presets seed_2012 (stamps = true read times) and report_2012 (the same chips
# stamped by sample index, reads 1.5 % slow). Per seed and preset: `trotlab simulate cheetah_run
# --seed S --duration 6 --imu P`, `trotlab estimate --filter ekf,vqf`, `trotlab evaluate
# --reference mocap --json` kept as OUT/P/seed_S.json. Summarise: scratch/realism4_table.py OUT.
# Usage: MUJOCO_GL=egl scratch/realism4_timebase.sh OUT "0 1 2 3 4" seed_2012 report_2012
set -euo pipefail
out=$1; seeds=$2; shift 2
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
for p in "$@"; do
  mkdir -p "$out/$p"
  for s in $seeds; do
    trotlab simulate cheetah_run --seed "$s" --duration 6 --imu "$p" -o "$tmp/run.mcap" > /dev/null
    trotlab estimate "$tmp/run.mcap" -o "$tmp/est.mcap" --filter ekf,vqf > /dev/null
    trotlab evaluate "$tmp/est.mcap" --reference mocap --json > "$out/$p/seed_$s.json"
    rm -f "$tmp/run.mcap" "$tmp/est.mcap"
  done
done
