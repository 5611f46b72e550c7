# Copyright 2026 wave_control maintainers
# SPDX-License-Identifier: Apache-2.0
"""
``torque_observer``: the reflected-torque observer (paper eqs 17-20) as a node.

Subscribes ``motor/joint_states``; publishes ``observer/joint_states`` (name ``[motor_joint]``,
θ and ω as received, effort = τ̂_ref [N m], the motor sample's stamp) and ``/diagnostics``.
Rejects (and counts) non-finite values, wrong array lengths, unknown joint names and repeated
stamps; a stamp that goes backwards, or a gap longer than ``max_gap_s``, resets the observer
with a WARN. ``g_dist_rad_s``, ``discretisation`` and the nominal values change at run time
(bumpless).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import replace
from typing import Any

from sensor_msgs.msg import JointState

from wave_control.core.observer import OBSERVER_PARAMS, ObserverConfig, TorqueObserver
from wave_control.core.params import ParamSpec
from wave_control.io.topics import MOTOR_JOINT, MOTOR_STATES, OBSERVER_STATES
from wave_control.nodes import _qos as qos
from wave_control.nodes._diagnostics import Diagnostics, OK, WARN
from wave_control.nodes._joint_input import JointInput
from wave_control.nodes._local_bus import BusNode
from wave_control.nodes._params import declare, guard_changes
from wave_control.nodes._realtime import REALTIME_PARAMS
from wave_control.nodes._runner import run_node

NODE_PARAMS: tuple[ParamSpec, ...] = (
    ParamSpec(name='max_gap_s', default=0.05, unit='s', low=0.0, low_exclusive=True,
              high=60.0, runtime=True,
              description='a longer gap between motor samples resets the observer'),
    ParamSpec(name='diagnostics_period_s', default=1.0, unit='s', low=0.01, high=3600.0,
              description='period of /diagnostics'),
)
_FIELDS = {
    'rate_hz': 'rate_hz', 'g_dist_rad_s': 'g_dist_rad_s', 'discretisation': 'discretisation',
    'nominal.inertia_kg_m2': 'inertia_kg_m2', 'nominal.damping_n_m_s_rad': 'damping_n_m_s_rad',
    'nominal.torque_constant_n_m_a': 'torque_constant_n_m_a',
    'drive_torque_constant_n_m_a': 'drive_torque_constant_n_m_a',
    'crank_radius_m': 'crank_radius_m',
}


class TorqueObserverNode(BusNode):
    """The reflected-torque observer."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__('torque_observer', **kwargs)
        values = declare(self, OBSERVER_PARAMS + NODE_PARAMS + REALTIME_PARAMS)
        self.observer = TorqueObserver(ObserverConfig.from_params(
            {k: v for k, v in values.items() if k in _FIELDS}))
        self.done = False
        self._input = JointInput(self, MOTOR_STATES, [MOTOR_JOINT],
                                 max_gap_s=values['max_gap_s'], on_reset=self.observer.reset)
        self._pub = qos.publisher(self, JointState, OBSERVER_STATES, 100)
        qos.subscription(self, JointState, MOTOR_STATES, self._on_motor, 100)
        self._out = JointState(name=[MOTOR_JOINT])
        self._diagnostics = Diagnostics(self)
        guard_changes(self, OBSERVER_PARAMS + NODE_PARAMS + REALTIME_PARAMS, self._apply_changes)
        self.create_timer(values['diagnostics_period_s'], self._publish_diagnostics)

    def _apply_changes(self, changes: Mapping[str, Any]) -> None:
        if 'max_gap_s' in changes:
            self._input.max_gap_s = changes['max_gap_s']
        fields = {_FIELDS[k]: v for k, v in changes.items() if k in _FIELDS}
        if fields:
            self.observer.reconfigure(replace(self.observer.config, **fields))
            self.get_logger().info(f'observer changed at run time: {fields}')

    def _on_motor(self, msg: JointState) -> None:
        row = self._input.accept(msg)
        if row is None:
            return
        position, velocity, effort = row[0]
        tau_hat = self.observer.update(effort, velocity)
        out = self._out
        out.header.stamp = msg.header.stamp
        out.position = [position]
        out.velocity = [velocity]
        out.effort = [tau_hat]
        self._pub.publish(out)

    def _publish_diagnostics(self) -> None:
        values: dict[str, object] = dict(self._input.counters)
        values['g_dist_rad_s'] = self.observer.config.g_dist_rad_s
        values['discretisation'] = self.observer.config.discretisation
        bad = self._input.rejected
        level = WARN if bad or self._input.counters['resets'] else OK
        text = f'{bad} motor samples rejected' if bad else 'running'
        self._diagnostics.publish(level, text, values)


def main(args: list[str] | None = None) -> int:
    """Entry point of ``ros2 run wave_control torque_observer``."""
    return run_node(TorqueObserverNode, args)


if __name__ == '__main__':
    raise SystemExit(main())
