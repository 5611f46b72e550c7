# Copyright 2026 wave_control maintainers
# SPDX-License-Identifier: Apache-2.0
"""
Algorithms of wave_control: plain Python/numpy, no ROS import.

The same code runs per sample inside the nodes, over whole records in the batch tools, and in
the tests.
"""
