# Copyright 2026 wave_control maintainers
# SPDX-License-Identifier: Apache-2.0
"""``python -m wave_control``."""

import sys

from wave_control.cli import main

sys.exit(main())
