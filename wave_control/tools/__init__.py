# Copyright 2026 wave_control maintainers
# SPDX-License-Identifier: Apache-2.0
"""Command-line tools behind ``python -m wave_control <command>``."""
