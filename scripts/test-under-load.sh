#!/usr/bin/env bash
# Copyright 2026 wave_control maintainers
# SPDX-License-Identifier: Apache-2.0
# The whole test suite with one core kept busy by another process (a busy loop at normal
# priority), as on a shared machine: the suite's tests assert what happened (counts, stamps,
# values), never a wall-clock window, so it must pass like this. Extra arguments go to pytest.
set -euo pipefail
repo=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
python3 -c 'while True: pass' &
load=$!
trap 'kill "$load" 2>/dev/null || true' EXIT
echo "busy loop on one core: pid $load" >&2
bash "$repo/scripts/test.sh" "$@"
