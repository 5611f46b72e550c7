# Copyright 2026 wave_control maintainers
# SPDX-License-Identifier: Apache-2.0
"""
``identifier``: the ``~/identify`` service (std_srvs/Trigger), the chain re-identified online.

Subscribes ``motor/joint_states`` (reliable, every sample) and keeps the last ``record_s``
seconds of the motor's angle and effort (``core/reidentify.py``). A ``~/identify`` call fits
the whole chain (masses, stiffnesses, dampers: ``identify --fit chain``) to the last impulse
test in that record, writes it as a chain file ``output_dir/chain_<k>.yaml`` (with a ``.json``
summary) and answers ``success`` with the file's absolute path as the message (or
``success: false`` and why). Handing the file to the estimator and the controller (their
``chain_file`` parameter, bumpless) is the caller's: ``experiment``'s ``reidentify`` phase
does both. The impulse test itself (hold, pulse, ring) is the controller's ``hold`` mode.
"""

from __future__ import annotations

import time
from typing import Any

from rclpy.node import Node
from sensor_msgs.msg import JointState
from std_srvs.srv import Trigger

from wave_control.core.errors import WaveControlError
from wave_control.core.reidentify import IDENTIFIER_PARAMS, MotorRecord, reidentify
from wave_control.io.chain_file import load_chain
from wave_control.io.reidentified import write_reidentification
from wave_control.io.topics import MOTOR_STATES
from wave_control.nodes import _qos as qos
from wave_control.nodes._joint_input import stamp_ns
from wave_control.nodes._params import declare
from wave_control.nodes._runner import run_node


class IdentifierNode(Node):
    """Keeps the motor record; ``~/identify`` fits the chain to its last impulse test."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__('identifier', **kwargs)
        self.values = declare(self, IDENTIFIER_PARAMS, refuse=False)
        self.chain = load_chain(self.values['chain_file'])
        self.record = MotorRecord(round(self.values['record_s'] * self.values['rate_hz']))
        self.done = False
        self.calls = 0
        qos.subscription(self, JointState, MOTOR_STATES, self._on_motor, 1000)
        self.create_service(Trigger, '~/identify', self._identify)

    def _on_motor(self, msg: JointState) -> None:
        if msg.position and msg.effort:
            self.record.append(stamp_ns(msg), msg.position[0], msg.effort[0])

    def _identify(self, _request: Trigger.Request, response: Trigger.Response,
                  ) -> Trigger.Response:
        started = time.monotonic()
        stamps, position, effort = self.record.arrays()
        window = self.get_parameter('window_s').value or None
        try:
            result = reidentify(stamps, position, effort, n=len(self.chain.masses_kg),
                                nominal=self.chain.nominal, window_s=window)
        except (WaveControlError, ValueError, ArithmeticError) as exc:
            response.success = False
            span = (f'{len(stamps)} samples, {stamps[0]}-{stamps[-1]} ns' if len(stamps)
                    else 'no samples')
            response.message = f'identification failed: {exc} (record: {span})'
            self.get_logger().warn(response.message)
            return response
        self.calls += 1
        fit = result.fit
        path = write_reidentification(result, self.chain.nominal,
                                      self.get_parameter('output_dir').value, self.calls,
                                      fit_wall_s=time.monotonic() - started)
        response.success = True
        response.message = str(path)
        self.get_logger().info(
            f'identified in {time.monotonic() - started:.2f} s: masses '
            f'{[round(float(m), 4) for m in fit.masses_kg]} kg, stiffness '
            f'{[round(float(k), 2) for k in fit.stiffness_n_m]} N/m -> {path}')
        return response


def main(args: list[str] | None = None) -> int:
    """Entry point of ``ros2 run wave_control identifier``."""
    return run_node(IdentifierNode, args)


if __name__ == '__main__':
    raise SystemExit(main())
