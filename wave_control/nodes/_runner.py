"""Run a node in the rclpy style with the EventsExecutor and a finite spin loop."""

from __future__ import annotations

import signal
import sys
from collections.abc import Callable, Sequence

import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node

from wave_control.core.errors import WaveControlError

SPIN_TIMEOUT_S = 0.1


def make_executor(context=None):
    """The EventsExecutor (holds 1 kHz across processes), or the default one if missing."""
    try:
        from rclpy.experimental import EventsExecutor
    except ImportError:  # pragma: no cover - older rclpy
        from rclpy.executors import SingleThreadedExecutor as EventsExecutor
    return EventsExecutor(context=context)


def _interrupt(_signum: int, _frame: object) -> None:
    raise KeyboardInterrupt


def run_node(factory: Callable[[], Node], args: Sequence[str] | None = None) -> int:
    """Create the node, spin until it is done or interrupted, shut down; return an exit code.

    A node signals a finished run by setting ``node.done = True``. A configuration error
    (:class:`~wave_control.core.errors.WaveControlError`) is logged and exits with code 2.
    SIGTERM is treated like Ctrl-C.
    """
    rclpy.init(args=args)
    signal.signal(signal.SIGTERM, _interrupt)
    node: Node | None = None
    code = 0
    try:
        node = factory()
        executor = make_executor()
        executor.add_node(node)
        while rclpy.ok() and not getattr(node, 'done', False):
            executor.spin_once(timeout_sec=SPIN_TIMEOUT_S)
    except WaveControlError as exc:
        print(f'[FATAL] {exc}', file=sys.stderr, flush=True)
        code = 2
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except RuntimeError:
        # SIGINT makes rclpy shut the context down; the EventsExecutor may then raise from
        # inside spin_once. That is a normal stop; anything else is re-raised.
        if rclpy.ok():
            raise
    finally:
        if node is not None:
            close = getattr(node, 'close', None)
            if close is not None:
                close()
            node.destroy_node()
        if rclpy.ok():
            rclpy.try_shutdown()
    return code
