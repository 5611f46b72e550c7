# Copyright 2026 wave_control maintainers  # noqa: A005 - a package module, not the stdlib's
# SPDX-License-Identifier: Apache-2.0
"""File input/output without ROS: rosbag2 files through rosbags, YAML configuration."""
