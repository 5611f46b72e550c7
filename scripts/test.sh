#!/usr/bin/env bash
# The whole test suite: set-up, ruff, pytest. Extra arguments go to pytest.
set -euo pipefail
repo=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
. "$repo/scripts/setup.sh"
cd "$repo"
# A private ROS domain per run and localhost-only discovery: parallel runs never meet.
export WAVE_CONTROL_TEST_DOMAIN=${WAVE_CONTROL_TEST_DOMAIN:-$(( 1 + $$ % 100 ))}
export ROS_DOMAIN_ID=$WAVE_CONTROL_TEST_DOMAIN
export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST
export MPLBACKEND=Agg
echo "ruff check ..."
ruff check .
# One pytest-xdist worker per core (at most 4; WAVE_CONTROL_TEST_WORKERS=1 runs in one process),
# whole files per worker, so a module's fixtures are made once.
workers=${WAVE_CONTROL_TEST_WORKERS:-$(nproc)}
[ "$workers" -gt 4 ] && workers=4
parallel=()
if [ "$workers" -gt 1 ] && python -c 'import xdist' 2>/dev/null; then
  parallel=(-n "$workers" --dist loadfile)
fi
set +e
python -m pytest -q -p no:cacheprovider "${parallel[@]}" "$@"
code=$?
set -e
if [ "$code" -eq 5 ]; then
  echo "pytest collected no tests: that is a failure, not a pass" >&2
  exit 1
fi
exit "$code"
