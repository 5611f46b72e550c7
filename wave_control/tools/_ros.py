# Copyright 2026 wave_control maintainers
# SPDX-License-Identifier: Apache-2.0
"""A tool's own rclpy node (experiment, faults, bench): a private context, spun on demand."""

from __future__ import annotations

from collections.abc import Callable
import time


class ToolNode:
    """An rclpy node on its own context and EventsExecutor; :meth:`close` shuts it down."""

    def __init__(self, name: str) -> None:
        import rclpy

        from wave_control.nodes._runner import make_executor

        self.context = rclpy.Context()
        rclpy.init(context=self.context)
        self.node = rclpy.create_node(name, context=self.context)
        self.executor = make_executor(self.context)
        self.executor.add_node(self.node)

    def spin_until(self, done: Callable[[], bool], timeout: float,
                   each: Callable[[], None] | None = None) -> bool:
        """Spin until ``done()`` (True) or ``timeout`` seconds (False); ``each()`` per spin."""
        deadline = time.monotonic() + timeout
        while not done():
            if time.monotonic() > deadline:
                return False
            self.executor.spin_once(timeout_sec=0.01)
            if each is not None:
                each()
        return True

    def spin(self, seconds: float) -> None:
        """Spin for a while."""
        self.spin_until(lambda: False, seconds)

    def close(self) -> None:
        """Destroy the node and shut its context down."""
        self.executor.shutdown()
        self.node.destroy_node()
        self.context.try_shutdown()
