# Copyright 2026 wave_control maintainers
# SPDX-License-Identifier: Apache-2.0
"""Thin rclpy nodes: parameters in, messages in, one call into ``wave_control.core``, out."""
