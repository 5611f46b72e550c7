#!/usr/bin/env bash
# The main job (for now: a simulated open-loop chirp of the default rig, with a plot).
# Output folder: first argument, default out/demo.
set -euo pipefail
repo=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
. "$repo/scripts/setup.sh"
cd "$repo"
out=${1:-out/demo}
export MPLBACKEND=Agg
python -m wave_control simulate simulate/chirp.yaml --out "$out" --plot
echo "report: $out/metrics.json, $out/positions.png; bag: $out/bag"
