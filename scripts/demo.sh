#!/usr/bin/env bash
# The main job: the recommended experiment on a live ROS graph (one process per node, lockstep):
# impulse test, identification, Kalman estimate + collocated PID, a 50 mm step of mass_3 and a
# load change; recorded, analysed, summarised. Output folder: first argument (default out/demo).
set -euo pipefail
repo=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
. "$repo/scripts/setup.sh"
cd "$repo"
out=${1:-out/demo}
export MPLBACKEND=Agg
wave-control experiment experiments/recommended.yaml --out "$out"
echo "open $out/report.md for the figures (bag: $out/bag, logs: $out/logs)"
