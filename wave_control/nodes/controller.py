"""``controller``: PID on the estimated position, wave-based control, hold, position moves.

Subscribes ``estimator/joint_states`` and ``observer/joint_states`` (paired by stamp) and
``controller/reference`` (``[x_ref]`` m); publishes ``motor/effort_command`` (``[τ]`` N m,
``layout.dim[0].label = stamp=<ns>`` of the sample it answers), ``controller/state`` (a
JointState stamped with that sample: the entries of
:data:`~wave_control.core.controller_state.STATE_NAMES` in ``position``, published after the
command) and ``/diagnostics``. In mode
``hold`` it still waits for the estimate (``hold_needs_estimate``), so that in lockstep the
estimator stays in the loop. It never subscribes to ``encoders/…``.

Non-finite estimates or samples → zero torque and an ERROR (counted); a bad reference is
rejected (non-finite, wrong length or outside ``reference_m``'s range) and the last
good one kept. ``mode``, ``target_mass``, gains and shaping change at
run time (bumpless: the PID integral and the wave state are kept).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

from rclpy.qos import QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray, MultiArrayDimension

from wave_control.core.controller import (
    CONTROLLER_PARAMS,
    ControlInput,
    Controller,
    ControllerConfig,
)
from wave_control.core.controller_state import STATE_NAMES, terms
from wave_control.core.errors import ParameterError
from wave_control.core.pairing import StampPairer
from wave_control.core.params import ParamSpec
from wave_control.io.topics import (
    CONTROLLER_STATE,
    EFFORT_COMMAND,
    ESTIMATOR_STATES,
    MOTOR_JOINT,
    OBSERVER_STATES,
    REFERENCE,
    mass_names,
)
from wave_control.nodes._diagnostics import ERROR, OK, WARN, Diagnostics
from wave_control.nodes._joint_input import JointInput, stamp_ns
from wave_control.nodes._local_bus import BusNode
from wave_control.nodes._params import PAIRING_PARAMS, declare, guard_changes
from wave_control.nodes._realtime import REALTIME_PARAMS
from wave_control.nodes._runner import run_node

REFERENCE_SPEC = ParamSpec(
    name='reference_m', default=0.0, unit='m', low=-100.0, high=100.0, runtime=True,
    description='the reference [m]; a controller/reference message in this range also sets it')
NODE_PARAMS: tuple[ParamSpec, ...] = (
    ParamSpec(name='n_masses', default=3, low=1, high=1000,
              description='number of masses in estimator/joint_states'),
    REFERENCE_SPEC,
    ParamSpec(name='hold_needs_estimate', default=True,
              description='in mode hold also wait for the estimate (keeps the estimator in '
                          'the lockstep loop); false: answer the observer alone'),
    ParamSpec(name='publish_state', default=True,
              description='publish controller/state (the terms of every command)'),
    *PAIRING_PARAMS,
)
_CONTROLLER_NAMES = {spec.name for spec in CONTROLLER_PARAMS}


class ControllerNode(BusNode):
    """Thin shell over :class:`~wave_control.core.controller.Controller`."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__('controller', **kwargs)
        values = declare(self, CONTROLLER_PARAMS + NODE_PARAMS + REALTIME_PARAMS)
        self._n_masses = values['n_masses']
        self._check_target(values['target_mass'])
        self._values = {k: v for k, v in values.items() if k in _CONTROLLER_NAMES}
        self.controller = Controller(ControllerConfig.from_params(self._values))
        self.done = False
        self.reference_m = values['reference_m']
        self._hold_needs_estimate = values['hold_needs_estimate']
        n = values['n_masses']
        self._pairs = StampPairer(values['pairing_window'])
        self.counters = dict.fromkeys(('commands', 'zero_torque_nonfinite', 'rejected_reference'),
                                      0)
        qos = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)
        gap = values['max_gap_s']
        self._observer_in = JointInput(self, OBSERVER_STATES, [MOTOR_JOINT], max_gap_s=gap,
                                       on_reset=self._reset, reset_on_gap=False)
        self._estimator_in = JointInput(self, ESTIMATOR_STATES, mass_names(n), max_gap_s=gap,
                                        fields=('position', 'velocity'), reset_on_gap=False)
        self._command_pub = self.create_publisher(Float64MultiArray, EFFORT_COMMAND, qos)
        self.create_subscription(JointState, OBSERVER_STATES, self._on_observer, qos)
        self.create_subscription(JointState, ESTIMATOR_STATES, self._on_estimate, qos)
        self.create_subscription(Float64MultiArray, REFERENCE, self._on_reference, qos)
        self._command = Float64MultiArray(data=[0.0])
        self._command.layout.dim = [MultiArrayDimension(label='', size=1, stride=1)]
        self._state_pub = (self.create_publisher(JointState, CONTROLLER_STATE, qos)
                           if values['publish_state'] else None)
        self._state = JointState(name=list(STATE_NAMES))
        self._diagnostics = Diagnostics(self)
        self._error_text = ''
        self._seen = (0, 0)  # (observer samples, commands) at the last diagnostics
        guard_changes(self, CONTROLLER_PARAMS + NODE_PARAMS + REALTIME_PARAMS, self._apply_changes)
        self.create_timer(values['diagnostics_period_s'], self._publish_diagnostics)
        self.get_logger().info(f"mode {self._values['mode']}, target mass_"
                               f"{self._values['target_mass']}")

    def _check_target(self, target: int) -> None:
        if target > self._n_masses:
            raise ParameterError(f"parameter 'target_mass' = {target} is out of range: the chain "
                                 f'has n_masses = {self._n_masses} (allowed [1, {self._n_masses}])')

    def _apply_changes(self, changes: Mapping[str, Any]) -> None:
        if 'target_mass' in changes:
            self._check_target(changes['target_mass'])
        values = dict(self._values)
        values.update({k: v for k, v in changes.items() if k in _CONTROLLER_NAMES})
        self.controller.configure(ControllerConfig.from_params(values))
        self._values = values
        if 'max_gap_s' in changes:
            self._observer_in.max_gap_s = self._estimator_in.max_gap_s = changes['max_gap_s']
        if 'reference_m' in changes:
            self.reference_m = changes['reference_m']
        self.get_logger().info(f'controller changed at run time: {sorted(changes)}')

    def _reset(self) -> None:
        self.controller = Controller(self.controller.config)
        self._pairs.clear()

    def _on_reference(self, msg: Float64MultiArray) -> None:
        if len(msg.data) != 1 or not REFERENCE_SPEC.low <= msg.data[0] <= REFERENCE_SPEC.high:
            self.counters['rejected_reference'] += 1
            self.get_logger().warn(f'{REFERENCE}: rejected {list(msg.data)} (want one value in '
                                   f'metres, {REFERENCE_SPEC.range_text()})',
                                   throttle_duration_sec=1.0)
            return
        self.reference_m = float(msg.data[0])

    def _on_observer(self, msg: JointState) -> None:
        row = self._observer_in.accept(msg)
        if row is None:
            return
        if self._values['mode'] == 'hold' and not self._hold_needs_estimate:
            n = len(self._estimator_in.expected)
            self._answer(stamp_ns(msg), row[0], ([0.0] * n, [0.0] * n))
            return
        self._pair(self._pairs.add(0, stamp_ns(msg), row[0]))

    def _on_estimate(self, msg: JointState) -> None:
        row = self._estimator_in.accept(msg)
        if row is not None:
            estimate = ([r[0] for r in row], [r[1] for r in row])
        elif self._estimator_in.last_reason.startswith('non-finite'):
            estimate = (list(msg.position), list(msg.velocity))  # answered with zero torque
        else:
            return
        self._pair(self._pairs.add(1, stamp_ns(msg), estimate))

    def _pair(self, pair: tuple[int, Any, Any] | None) -> None:
        if pair is not None:
            self._answer(*pair)

    def _answer(self, stamp: int, observed: tuple[float, float, float],
                estimate: tuple[list[float], list[float]]) -> None:
        positions, velocities = estimate
        torque_from_controller = False
        if not all(math.isfinite(v) for v in (*positions, *velocities)):
            torque = 0.0
            self.counters['zero_torque_nonfinite'] += 1
            self._error_text = 'non-finite estimate: zero torque'
            self.get_logger().error(f'{ESTIMATOR_STATES}: non-finite estimate -> zero torque',
                                    throttle_duration_sec=1.0)
        else:
            position, velocity, tau_hat = observed
            if self._values['mode'] == 'hold':  # the hold loop uses the motor alone
                positions, velocities = [0.0] * len(positions), [0.0] * len(velocities)
            torque = self.controller.update(ControlInput(
                stamp * 1e-9, position, velocity, tau_hat, positions, velocities,
                self.reference_m))
            torque_from_controller = True
        self._command.data = [torque]
        self._command.layout.dim[0].label = f'stamp={stamp}'
        self._command_pub.publish(self._command)
        self.counters['commands'] += 1
        if self._state_pub is not None:
            state = self.controller.terms if torque_from_controller else None
            if state is None:
                state = terms(self._values['mode'], self.controller.phase, self.reference_m,
                              math.nan, 0.0, 0.0, 0.0, 0.0, torque)
            self._state.header.stamp.sec, self._state.header.stamp.nanosec = divmod(
                stamp, 1_000_000_000)
            self._state.position = list(state)
            self._state_pub.publish(self._state)

    def _publish_diagnostics(self) -> None:
        values: dict[str, object] = dict(self.counters)
        values['unpaired_dropped'] = self._pairs.dropped
        values.update({f'observer_{k}': v for k, v in self._observer_in.counters.items()})
        values.update({f'estimator_{k}': v for k, v in self._estimator_in.counters.items()})
        values['mode'] = self._values['mode']
        values['phase'] = self.controller.phase
        values['reference_m'] = self.reference_m
        values['torque_command_n_m'] = self._command.data[0]
        seen = (self._observer_in.counters['accepted'], self.counters['commands'])
        if seen[0] > self._seen[0] and seen[1] == self._seen[1]:
            self._error_text = ('estimates stale: motor samples arrive but no estimate pairs with '
                                'them; no command is sent, the driver times out to zero torque')
            self.get_logger().error(self._error_text, throttle_duration_sec=5.0)
        self._seen = seen
        if self._error_text:
            level, text = ERROR, self._error_text
            self._error_text = ''
        elif self._observer_in.rejected or self._estimator_in.rejected or \
                self.counters['rejected_reference']:
            level, text = WARN, 'inputs rejected'
        else:
            level, text = OK, f'{values["mode"]}: {values["phase"]}'
        self._diagnostics.publish(level, text, values)


def main(args: list[str] | None = None) -> int:
    """Entry point of ``ros2 run wave_control controller``."""
    return run_node(ControllerNode, args)


if __name__ == '__main__':
    raise SystemExit(main())
