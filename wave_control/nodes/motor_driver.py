# Copyright 2026 wave_control maintainers
# SPDX-License-Identifier: Apache-2.0
"""
``motor_driver``: the motor (simulated rig) as the only sensor of the chain.

Publishes ``motor/joint_states`` (θ, ω, τ_m = k_tn i_meas), ``encoders/joint_states``
(verification only), ``/diagnostics`` and, in lockstep, ``/clock``; subscribes
``motor/effort_command`` (``[τ_cmd]`` N m).

Modes: ``realtime`` runs a wall-clock loop at ``rate_hz``. ``lockstep`` publishes ``/clock``
and advances one sample when the command answering the previous sample arrives (or after
``lockstep_timeout_s``, a missed command that applies zero torque), so a seeded run is
repeatable bit for bit.

Safety: commands are clipped to the drive's torque and current limits; NaN/Inf give zero
torque; in realtime a command is held for at most ``command_timeout_periods`` periods, then
zero torque. Commands naming a sample not yet published, or older than the one applied, are
rejected. ``/diagnostics`` reports the largest torque asked for and applied, and the longest
non-zero torque held without a new command (in periods).

A command may name the sample it answers in ``layout.dim[0].label`` as ``stamp=<ns>``; the
driver then measures the sample-to-command latency and, in lockstep, ignores late answers.
"""

from __future__ import annotations

from collections import OrderedDict
from collections.abc import Callable, Mapping
import itertools
import time
from typing import Any

from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray
from std_srvs.srv import Trigger

from wave_control.core.command_gate import CommandGate
from wave_control.core.command_gate import COUNTERS as GATE_COUNTERS
from wave_control.core.errors import ParameterError
from wave_control.core.metrics import LatencyHistogram
from wave_control.core.params import require_length, subset
from wave_control.core.rig import RIG_PARAMS, RigConfig
from wave_control.io.topics import (
    CLOCK,
    EFFORT_COMMAND,
    ENCODER_STATES,
    mass_names,
    MOTOR_JOINT,
    MOTOR_STATES,
    parse_stamp_label,
)
from wave_control.nodes import _qos as qos
from wave_control.nodes._diagnostics import Diagnostics, ERROR, OK, WARN
from wave_control.nodes._drive_backends import DriveBackend, make_backend
from wave_control.nodes._local_bus import BusNode
from wave_control.nodes._params import declare, guard_changes
from wave_control.nodes._runner import run_node
from wave_control.nodes._sim_time import keep_system_clock
from wave_control.nodes.specs import NODE_SPECS

_RUNTIME_RIG = {spec.name: spec.field for spec in RIG_PARAMS if spec.runtime}
"""Run-time rig parameters → the RigConfig field each changes."""


def command_stamp(message: Float64MultiArray) -> int | None:
    """Stamp [ns] of the sample a command answers, from ``layout.dim[0].label``, if given."""
    return parse_stamp_label(message.layout.dim[0].label) if message.layout.dim else None


LATENCY_MEMORY = 1000
"""Samples whose publication time is kept, to measure the latency of late commands too."""


class MotorDriverNode(BusNode):
    """The simulated motor driver."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__('motor_driver', **kwargs)
        specs = NODE_SPECS['motor_driver']
        values = declare(self, specs)
        rig_config = RigConfig.from_params(subset(values, RIG_PARAMS))
        self.backend: DriveBackend = make_backend(rig_config, values)
        self._sample_index = 0
        self.mode = values['mode']
        if self.mode == 'lockstep':
            keep_system_clock(self)  # the source of /clock
        self.lockstep_timeout_s = values['lockstep_timeout_s']
        self.pause_at_ns = round(values['pause_at_s'] * 1e9)
        self.mark_at_ns = round(values['mark_at_s'] * 1e9)
        self._first_stamp_ns: int | None = None
        self._elapsed_ns = -1
        self._last_tick: float | None = None
        self.paused = False
        self.start_min_subscribers = values['start_min_subscribers']
        self.start_settle_s = values['start_settle_s']
        self._matched_since: float | None = None
        # A real drive has verification encoders only when an encoder node is configured.
        self.publish_encoders = values['publish_encoders'] and (
            values['backend'] == 'sim' or values['canopen.encoder_node_id'] > 0)
        config = self.backend.config
        self.period_ns = config.period_ns
        self.max_samples = (round(values['duration_s'] * config.rate_hz)
                            if values['duration_s'] > 0 else None)
        self.done = False
        self.counters = dict.fromkeys(
            ('samples', *GATE_COUNTERS, 'missed_commands', 'late_ticks', 'overrun_cycles'), 0)
        # The command rules (core): rejects, NaN/Inf, the hold and its timeout; shares counters.
        self.gate = CommandGate(timeout_periods=values['command_timeout_periods'],
                                lockstep=self.mode == 'lockstep', counters=self.counters)
        self.applied_torque_max_n_m = 0.0
        self.held_without_command_max_periods = 0
        self._window_max = [0.0, 0]  # torque applied, periods held: since the last diagnostics
        self._command_answered: int | None = None
        self._latencies: list[float] = []
        self._run_latencies = LatencyHistogram()  # the whole run's, summarised at close
        self._published_wall: OrderedDict[int, float] = OrderedDict()  # stamp → published at
        self._tick_times: list[float] = []
        self._last_sample_wall = 0.0
        self._sample_stamp_ns = 0
        self._started = False
        self._resume_timer = None

        # 1000 samples of history: a reader stalled for up to a second (the recorder, while
        # another process starts on a small machine) still gets every sample.
        self._motor_pub = qos.publisher(self, JointState, MOTOR_STATES, 1000)
        self._encoder_pub = (qos.publisher(self, JointState, ENCODER_STATES, 1000)
                             if self.publish_encoders else None)
        self._clock_pub = (qos.publisher(self, Clock, CLOCK, 1000)
                           if self.mode == 'lockstep' else None)
        self._command_sub = qos.subscription(self, Float64MultiArray, EFFORT_COMMAND,
                                             self._on_command, 1000)
        self._motor_msg = JointState(name=[MOTOR_JOINT])
        self._encoder_msg = JointState(name=mass_names(config.n))
        self._diagnostics = Diagnostics(self, hardware_id=self.backend.name)
        self.create_service(Trigger, '~/reset', self._on_reset)
        guard_changes(self, specs, self._prepare)
        self.create_timer(values['diagnostics_period_s'], self._publish_diagnostics)
        if self.mode == 'realtime':
            self._timer = self.create_timer(config.period_s, self._on_tick)
        else:
            self._timer = self.create_timer(0.01, self._lockstep_poll)
        self.get_logger().info(
            f'{self.backend.name} backend, {config.n} masses, {config.rate_hz:g} Hz, mode '
            f'{self.mode}, torque limit {config.torque_limit_n_m:g} N m'
        )

    # ----------------------------------------------------------------- parameters
    def _prepare(self, changes: Mapping[str, Any]) -> Callable[[], None]:
        """Check run-time changes; return their effect (applied after the set)."""
        fault = changes.get('canopen.emulator_fault', 'none')
        if fault != 'none' and not self.backend.can_inject:
            raise ParameterError("parameter 'canopen.emulator_fault' needs backend canopen "
                                 'with canopen.emulate')
        rig_changes = {_RUNTIME_RIG[k]: (tuple(v) if isinstance(v, list) else v)
                       for k, v in changes.items() if k in _RUNTIME_RIG}
        refused = sorted(set(rig_changes) - self.backend.runtime_fields)
        if refused:
            raise ParameterError(f'the {self.backend.name} backend cannot change '
                                 f'{", ".join(refused)} at run time')
        if 'load_masses_kg' in rig_changes and len(rig_changes['load_masses_kg']) != \
                self.backend.config.n:
            require_length('plant.chain.load_masses_kg', rig_changes['load_masses_kg'],
                           self.backend.config.n, 'plant.chain.masses_kg')

        def apply() -> None:
            if 'pause_at_s' in changes:
                self.pause_at_ns = round(changes['pause_at_s'] * 1e9)
                self._resume_timer = self._resume_timer or self.create_timer(0.001,
                                                                             self._resume)
            if 'mark_at_s' in changes:
                self.mark_at_ns = round(changes['mark_at_s'] * 1e9)
                if 0 < self.mark_at_ns <= self._elapsed_ns:  # already passed: say so now
                    self.mark_at_ns = 0
                    self._publish_diagnostics()
            if 'command_timeout_periods' in changes:
                self.gate.timeout_periods = changes['command_timeout_periods']
            if rig_changes:
                self.backend.reconfigure(**rig_changes)
                self.get_logger().info(f'rig changed at run time: {rig_changes}')
            if fault != 'none':
                self.backend.inject(fault)
                self.get_logger().warn(f'emulated drive: injected {fault}')

        return apply

    def _on_reset(self, _request: Trigger.Request, response: Trigger.Response
                  ) -> Trigger.Response:
        """``~/reset``: clear a latched drive fault and re-enable (never automatic)."""
        response.success, response.message = self.backend.reset()
        log = self.get_logger().info if response.success else self.get_logger().error
        log(f'reset: {response.message}')
        return response

    # ----------------------------------------------------------------- commands
    def _now(self) -> float:
        return time.monotonic()

    def _on_command(self, message: Float64MultiArray) -> None:
        verdict = self.gate.accept(message.data, command_stamp(message),
                                   sample_stamp_ns=self._sample_stamp_ns, started=self._started)
        if verdict.value is None and verdict.reason:
            self.get_logger().warn(f'{EFFORT_COMMAND}: rejected {verdict.reason}',
                                   throttle_duration_sec=1.0)
            return
        if verdict.answered is not None:
            published = self._published_wall.get(verdict.answered)
            if published is not None:  # late answers too: the figure is not cut at a period
                latency = self._now() - published
                self._latencies.append(latency)
                self._run_latencies.add(latency)
        if verdict.value is None:  # a late answer in lockstep: counted, nothing applied
            return
        if verdict.reason:
            self.get_logger().warn(f'{EFFORT_COMMAND}: {verdict.reason}',
                                   throttle_duration_sec=1.0)
        if self.mode == 'lockstep' and self._started and self._command_answered is None:
            self._command_answered = self._sample_stamp_ns
            self._lockstep_advance(verdict.value)

    def _held_command(self) -> float:
        """Realtime: the command for the coming period, zero once it is stale."""
        command, stale = self.gate.held()
        if stale:
            timeout = self.gate.timeout_periods
            self.get_logger().warn(f'no command for more than command_timeout_periods='
                                   f'{timeout} periods: zero torque')
            self.backend.latch(f'stale command (none for {timeout} periods)')
        return command

    def _apply(self, command: float) -> None:
        """Advance the rig one period under ``command`` and account for what was applied."""
        self.backend.advance(command)
        self._sample_index += 1
        applied = abs(self.backend.applied_torque_n_m)
        self.applied_torque_max_n_m = max(self.applied_torque_max_n_m, applied)
        window = self._window_max
        window[0] = max(window[0], applied)
        # A held command (the drive's own soft-limit braking is no command)
        if command != 0.0 and applied > 0.0 and self.gate.periods_since_command is not None:
            held = self.gate.periods_since_command
            self.held_without_command_max_periods = max(self.held_without_command_max_periods,
                                                        held)
            window[1] = max(window[1], held)

    # ----------------------------------------------------------------- sampling
    def _publish_sample(self, stamp_ns: int) -> None:
        measured = self.backend.sample()
        if measured is None:  # a real drive that did not answer this SYNC in time
            return
        motor, truth = measured
        sec, nanosec = divmod(stamp_ns, 1_000_000_000)
        msg = self._motor_msg
        msg.header.stamp.sec = sec
        msg.header.stamp.nanosec = nanosec
        msg.position = [motor.position_rad]
        msg.velocity = [motor.velocity_rad_s]
        msg.effort = [motor.effort_n_m]
        self._sample_stamp_ns = stamp_ns
        # before publishing: in-process subscribers may answer (and the next sample be
        # published, lockstep) inside publish()
        if self._first_stamp_ns is None:
            self._first_stamp_ns = stamp_ns
        self._elapsed_ns = stamp_ns - self._first_stamp_ns
        self._last_sample_wall = self._now()
        self._published_wall[stamp_ns] = self._last_sample_wall
        if len(self._published_wall) > LATENCY_MEMORY:
            self._published_wall.popitem(last=False)
        if self._encoder_pub is not None and truth is not None:  # first: see above
            enc = self._encoder_msg
            enc.header.stamp.sec = sec
            enc.header.stamp.nanosec = nanosec
            enc.position = truth.positions_m.tolist()
            enc.velocity = truth.velocities_m_s.tolist()
            self._encoder_pub.publish(enc)
        self._motor_pub.publish(msg)
        self.counters['samples'] += 1
        if 0 < self.mark_at_ns <= self._elapsed_ns:
            self.mark_at_ns = 0
            self._publish_diagnostics()  # tells an experiment that the boundary was passed
        if self.max_samples is not None and self.counters['samples'] >= self.max_samples:
            self.done = True

    def _ready_to_start(self, minimum: int, *, commands: bool = False) -> bool:
        matched = self._motor_pub.get_subscription_count() >= minimum and (
            not commands or self._command_sub.get_publisher_count() > 0)
        if not matched:
            self._matched_since = None
            return False
        if self._matched_since is None:
            self._matched_since = self._now()
        return self._now() - self._matched_since >= self.start_settle_s

    def _on_tick(self) -> None:
        if not self._started and not self._ready_to_start(self.start_min_subscribers):
            return
        now = self._now()
        self._tick_times.append(now)
        if self._last_tick is not None:
            periods = (now - self._last_tick) / self.backend.config.period_s
            if periods > 1.5:  # this cycle started late: round(periods) - 1 were skipped
                self.counters['late_ticks'] += 1
                self.counters['overrun_cycles'] += round(periods) - 1
        self._last_tick = now
        if self._started:
            self._apply(self._held_command())
        self._started = True
        self._publish_sample(self.get_clock().now().nanoseconds)

    # ----------------------------------------------------------------- lockstep
    def _lockstep_poll(self) -> None:
        if not self._started:
            if not self._ready_to_start(max(1, self.start_min_subscribers), commands=True):
                return
            self._started = True
            self._lockstep_publish()
            return
        if (self._command_answered is None
                and self._now() - self._last_sample_wall > self.lockstep_timeout_s):
            self.counters['missed_commands'] += 1
            self.get_logger().warn(
                f'lockstep: no command within {self.lockstep_timeout_s:g} s for sample '
                f'{self._sample_index}: zero torque', throttle_duration_sec=1.0)
            self._command_answered = self._sample_stamp_ns
            self._lockstep_advance(0.0)

    def _resume(self) -> None:
        if self._resume_timer is not None:
            self._resume_timer.cancel()
            self.destroy_timer(self._resume_timer)
            self._resume_timer = None
        if self.paused:
            self._lockstep_publish()

    def _lockstep_publish(self) -> None:
        stamp_ns = self._sample_index * self.period_ns
        self.paused = 0 < self.pause_at_ns <= stamp_ns
        if self.paused:
            self._command_answered = stamp_ns  # nothing is waited for while paused
            self._paused_at_ns = stamp_ns
            self._publish_diagnostics()  # tells an experiment that the driver now holds
            return
        clock = Clock()
        clock.clock.sec, clock.clock.nanosec = divmod(stamp_ns, 1_000_000_000)
        self._clock_pub.publish(clock)
        self._command_answered = None
        self._publish_sample(stamp_ns)

    def _lockstep_advance(self, command: float) -> None:
        if self.done:
            return
        self._apply(command)
        self._lockstep_publish()

    def close(self) -> None:
        """Release the motor; say how many samples were published (for the recorder's loss)."""
        self.backend.close()
        self.get_logger().info(f"published {self.counters['samples']} samples")
        run = self._run_latencies
        if run.count:
            self.get_logger().info(
                f'sample-to-command latency at the driver: p50 {run.percentile(50) * 1e3:.3f} '
                f'ms, p99 {run.percentile(99) * 1e3:.3f} ms, max {run.max_s * 1e3:.3f} ms over '
                f'{run.count} commands')

    # ----------------------------------------------------------------- diagnostics
    def _publish_diagnostics(self) -> None:
        values: dict[str, object] = dict(self.counters)
        values['mode'] = self.mode
        values['paused'] = self.paused
        if self.paused:
            values['paused_at_ns'] = self._paused_at_ns
        values['elapsed_ns'] = self._elapsed_ns
        if self._first_stamp_ns is not None:
            values['first_stamp_ns'] = self._first_stamp_ns
        run = self._run_latencies
        if run.count:
            values['latency_run_p50_s'] = run.percentile(50)
            values['latency_run_p99_s'] = run.percentile(99)
            values['latency_run_max_s'] = run.max_s
            values['latency_run_count'] = run.count
        values['subscribers'] = self._motor_pub.get_subscription_count()
        values['started'] = self._started
        values['torque_command_n_m'] = self.gate.command_n_m
        values['torque_limit_n_m'] = self.backend.config.torque_limit_n_m
        backend = self.backend.diagnostics()
        values.update(backend)
        values['torque_command_max_n_m'] = self.gate.command_max_n_m
        values['torque_applied_max_n_m'] = self.applied_torque_max_n_m
        values['held_without_command_max_periods'] = self.held_without_command_max_periods
        values['torque_applied_recent_max_n_m'], values['held_recent_max_periods'] = \
            self._window_max
        self._window_max = [0.0, 0]
        ticks = self._tick_times
        if len(ticks) > 1:
            intervals = [b - a for a, b in itertools.pairwise(ticks)]
            mean = sum(intervals) / len(intervals)
            values['rate_hz'] = 1.0 / mean if mean > 0 else 0.0
            values['jitter_max_s'] = max(abs(i - self.backend.config.period_s)
                                         for i in intervals)
            self._tick_times = ticks[-1:]
        if self._latencies:
            ordered = sorted(self._latencies)
            values['latency_p50_s'] = ordered[len(ordered) // 2]
            values['latency_max_s'] = ordered[-1]
            self._latencies.clear()
        rejected = sum(v for k, v in self.counters.items() if k.startswith('rejected'))
        if self.backend.faulted:
            level, text = ERROR, f'drive fault latched ({values["fault"]}): zero torque, quick ' \
                'stop; call ~/reset to re-enable'
        elif self.counters['missed_commands'] or self.counters['stale_command_samples']:
            level, text = WARN, 'commands missing or stale (zero torque applied)'
        elif rejected:
            level, text = WARN, f'{rejected} invalid commands rejected'
        elif backend.get('position_limited_samples'):
            level, text = WARN, 'motor beyond drive.position_limit_rad: outward torque zeroed'
        else:
            level, text = OK, 'running'
        if self.done:
            text = f'finished: {text}'
        self._diagnostics.publish(level, text, values)


def main(args: list[str] | None = None) -> int:
    """Entry point of ``ros2 run wave_control motor_driver``."""
    return run_node(MotorDriverNode, args)


if __name__ == '__main__':
    raise SystemExit(main())
