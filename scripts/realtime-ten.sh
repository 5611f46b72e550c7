#!/usr/bin/env bash
# Run the recommended experiment in real time ten times in a row and count the runs that
# complete (each in out/realtime-ten/run_NN; the counts in out/realtime-ten/repeat.json).
# Extra arguments go to `wave-control experiment` (e.g. --graph processes, --realtime-priority 50).
set -euo pipefail
cd "$(dirname "$0")/.."
. scripts/setup.sh >/dev/null
exec wave-control experiment experiments/recommended.yaml --mode realtime --repeat 10 \
  --out "${OUT:-out/realtime-ten}" "$@"
