"""``composed``: driver, observer, estimator and controller in one process on one executor.

For small computers and for the benchmark: the same nodes and parameters as the separate
executables (``--ros-args --params-file`` applies to each by its node name), one EventsExecutor.
"""

from __future__ import annotations

import sys

import rclpy

from wave_control.core.errors import WaveControlError
from wave_control.nodes._runner import make_executor


def main(args: list[str] | None = None) -> int:
    """Entry point of ``ros2 run wave_control composed``."""
    from wave_control.nodes.controller import ControllerNode
    from wave_control.nodes.motor_driver import MotorDriverNode
    from wave_control.nodes.position_estimator import PositionEstimatorNode
    from wave_control.nodes.torque_observer import TorqueObserverNode

    rclpy.init(args=args)
    nodes = []
    code = 0
    try:
        # Consumers first, so the driver finds its subscribers at its first sample.
        for factory in (TorqueObserverNode, PositionEstimatorNode, ControllerNode,
                        MotorDriverNode):
            nodes.append(factory())
        executor = make_executor()
        for node in nodes:
            executor.add_node(node)
        driver = nodes[-1]
        while rclpy.ok() and not driver.done:
            executor.spin_once(timeout_sec=0.1)
    except WaveControlError as exc:
        print(f'[FATAL] {exc}', file=sys.stderr, flush=True)
        code = 2
    except KeyboardInterrupt:
        pass
    except RuntimeError:
        if rclpy.ok():
            raise
    finally:
        for node in nodes:
            close = getattr(node, 'close', None)
            if close is not None:
                close()
            node.destroy_node()
        rclpy.try_shutdown()
    return code


if __name__ == '__main__':
    raise SystemExit(main())
