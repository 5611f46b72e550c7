# Copyright 2026 wave_control maintainers
# SPDX-License-Identifier: Apache-2.0
"""
``use_sim_time``: every node follows ``/clock`` when asked, except the clock's own source.

rclpy gives every node the ``use_sim_time`` parameter; with it true the node's clock (its
timers, the stamps of ``/diagnostics``, the recorder's receive times) follows ``/clock``. The
lockstep driver *publishes* ``/clock``: following it would stop its own timers, so it keeps the
system clock whatever a params file (e.g. a shared ``/**:`` block) says, and refuses a run-time
change.
"""

from __future__ import annotations

from rcl_interfaces.msg import SetParametersResult
from rclpy.node import Node
from rclpy.parameter import Parameter

USE_SIM_TIME = 'use_sim_time'


def keep_system_clock(node: Node) -> None:
    """Make ``node`` (the source of ``/clock``) ignore ``use_sim_time``."""
    if node.get_parameter(USE_SIM_TIME).value:
        node.set_parameters([Parameter(USE_SIM_TIME, Parameter.Type.BOOL, False)])
        node.get_logger().info('use_sim_time ignored: this node is the source of /clock')

    def refuse(params: list[Parameter]) -> SetParametersResult:
        for param in params:
            if param.name == USE_SIM_TIME and param.value:
                return SetParametersResult(
                    successful=False,
                    reason='this node publishes /clock; it cannot follow it (use_sim_time)')
        return SetParametersResult(successful=True)

    node.add_on_set_parameters_callback(refuse)
