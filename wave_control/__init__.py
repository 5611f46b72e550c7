# Copyright 2026 wave_control maintainers
# SPDX-License-Identifier: Apache-2.0
"""wave_control: sensorless wave-based control of a motor-driven flexible chain."""

__version__ = '0.1.0'
