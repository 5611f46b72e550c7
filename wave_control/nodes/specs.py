# Copyright 2026 wave_control maintainers
# SPDX-License-Identifier: Apache-2.0
"""
Every node's declared parameters, in one ROS-free table (the tools check files with it).

The algorithms' parameters are in ``core`` (``RIG_PARAMS``, ``OBSERVER_PARAMS``,
``ESTIMATOR_PARAMS``, ``CONTROLLER_PARAMS``, ``CHAIN_PARAMS``); what only a node has (timing,
pairing, diagnostics, its backend) is here; :data:`NODE_SPECS` gives each node the whole of
what it declares.
"""

from __future__ import annotations

from dataclasses import replace

from wave_control.core.chain_model import CHAIN_FILE_SPEC
from wave_control.core.controller import CONTROLLER_PARAMS
from wave_control.core.delay import DELAY_COMPENSATION_PARAMS
from wave_control.core.estimators.config import ESTIMATOR_PARAMS
from wave_control.core.estimators.mismatch import MISMATCH_PARAMS
from wave_control.core.observer import OBSERVER_PARAMS
from wave_control.core.params import DIAGNOSTICS_PERIOD_SPEC, MAX_GAP_SPEC, ParamSpec
from wave_control.core.rig import RIG_PARAMS
from wave_control.nodes._drive_backends import CANOPEN_PARAMS
from wave_control.nodes._realtime import REALTIME_PARAMS

PAIRING_PARAMS: tuple[ParamSpec, ...] = (
    MAX_GAP_SPEC,
    ParamSpec(name='pairing_window', default=50, low=1, high=100000,
              description='unpaired samples kept while waiting for their partner'),
    DIAGNOSTICS_PERIOD_SPEC,
)
"""Parameters of the nodes that pair two input topics by stamp."""

DRIVER_PARAMS: tuple[ParamSpec, ...] = (
    ParamSpec(name='backend', default='sim', choices=('sim', 'canopen'),
              description='motor backend: sim (the simulated rig) or canopen (a CiA 402 drive '
                          'in cyclic synchronous torque mode, see the canopen.* parameters)'),
    ParamSpec(name='mode', default='realtime', choices=('realtime', 'lockstep'),
              description='realtime wall-clock loop, or lockstep with /clock'),
    ParamSpec(name='autostart', default=True,
              description='configure and activate the (lifecycle) node at start; false: wait '
                          'unconfigured for the lifecycle services (configure, activate)'),
    ParamSpec(name='command_source', default='',
              description='the node whose motor/effort_command is accepted (a name, or '
                          '/ns/name); empty: the first publisher heard after activation '
                          'claims the motor; others are rejected'),
    ParamSpec(name='command_timeout_periods', default=3, low=1, high=1_000_000, runtime=True,
              description='realtime: with no new command for more than this many sample '
                          'periods the command is stale: zero torque and a WARN'),
    ParamSpec(name='command_max_age_s', default=0.25, unit='s', low=0.0, high=3600.0,
              description='realtime: a command answering a sample older than this is '
                          'rejected (commands resent after a network outage); 0: any age'),
    ParamSpec(name='lockstep_timeout_s', default=10.0, unit='s', low=0.0, low_exclusive=True,
              high=3600.0, description='lockstep: wall time to wait for a command, then a '
                                       'missed command (zero torque; the run is no longer '
                                       'exact)'),
    ParamSpec(name='start_min_subscribers', default=0, low=0, high=1000,
              description='matched motor/joint_states subscriptions (and, in lockstep, a '
                          'command publisher) before the first sample'),
    ParamSpec(name='start_settle_s', default=0.25, unit='s', low=0.0, high=60.0,
              description='wait this long after the subscribers matched before the first '
                          'sample (matching is seen by the publisher first; the reader may '
                          'still drop the first samples)'),
    ParamSpec(name='pause_at_s', default=0.0, unit='s', low=0.0, high=1.0e7, runtime=True,
              description='lockstep: hold before the first sample at or after this time until '
                          'it is raised (0 = never); lets an experiment switch phases exactly'),
    ParamSpec(name='duration_s', default=0.0, unit='s', low=0.0, high=1.0e7,
              description='stop after this much simulated time (0 = until stopped)'),
    ParamSpec(name='publish_encoders', default=True,
              description='publish verification data on encoders/joint_states'),
    DIAGNOSTICS_PERIOD_SPEC,
    ParamSpec(name='mark_at_s', default=0.0, unit='s', low=0.0, high=1.0e7, runtime=True,
              description='publish /diagnostics at once at the first sample whose elapsed time '
                          '(stamp minus the first stamp) is at or after this (0 = never): how '
                          'an experiment learns from the driver itself that a phase boundary '
                          'was passed, in realtime as in lockstep'),
)

OBSERVER_NODE_PARAMS: tuple[ParamSpec, ...] = (
    replace(MAX_GAP_SPEC, description='a longer gap between motor samples resets the observer'),
    DIAGNOSTICS_PERIOD_SPEC,
)

ESTIMATOR_NODE_PARAMS: tuple[ParamSpec, ...] = (
    *PAIRING_PARAMS,
    ParamSpec(name='reload.replay_s', default=0.0, unit='s', low=0.0, high=30.0, runtime=True,
              description='setting it > 0 makes the Kalman filter re-run the last this-many '
                          'seconds of samples on the model it has after the same call (give '
                          'it with a new chain_file, atomically: the samples a '
                          're-identification fitted it to); 0 = keep the state'),
)

REFERENCE_SPEC = ParamSpec(
    name='reference_m', default=0.0, unit='m', low=-100.0, high=100.0, runtime=True,
    description='the reference [m]; a controller/reference message in this range also sets it')
CONTROLLER_NODE_PARAMS: tuple[ParamSpec, ...] = (
    ParamSpec(name='n_masses', default=0, low=0, high=1000,
              description='deprecated: the chain model gives the number of masses (0 = from '
                          'the chain; another value must agree with it)'),
    REFERENCE_SPEC,
    ParamSpec(name='apply_at_s', default=0.0, unit='s', low=0.0, high=1.0e6, runtime=True,
              description='the other values of a run-time change that sets this take effect on '
                          'the first motor sample this long after the first one answered (a '
                          'realtime experiment schedules its modes and references so); 0 = at '
                          'once'),
    ParamSpec(name='hold_needs_estimate', default=True,
              description='in mode hold also wait for the estimate (keeps the estimator in '
                          'the lockstep loop); false: answer the observer alone'),
    ParamSpec(name='publish_state', default=True,
              description='publish controller/state (the terms of every command)'),
    *PAIRING_PARAMS,
)

RECORDER_PARAMS: tuple[ParamSpec, ...] = (
    ParamSpec(name='output', default='', description='bag folder to create (required)'),
    ParamSpec(name='storage', default='mcap', choices=('mcap', 'sqlite3'),
              description='rosbag2 storage plugin'),
    ParamSpec(name='compression', default='none', choices=('none', 'zstd'),
              description='zstd compression (mcap: chunks; sqlite3: per message)'),
    ParamSpec(name='topics', default='', description='comma-separated topics; empty = every '
              'contract topic'),
    ParamSpec(name='topic_regex', default='', description='also record topics matching this'),
    ParamSpec(name='split_size_mb', default=0.0, unit='MiB', low=0.0, high=1.0e6,
              description='continue the bag in a new file (<bag>_N.mcap) after this much data '
                          '(0 = never)'),
    ParamSpec(name='split_duration_s', default=0.0, unit='s', low=0.0, high=1.0e7,
              description='continue the bag in a new file (<bag>_N.mcap) after this long '
                          '(0 = never)'),
    ParamSpec(name='flush_period_s', default=0.1, unit='s', low=0.001, high=60.0,
              description='data older than this is on disk (what a SIGKILL can lose)'),
    ParamSpec(name='rate_hz', default=1000.0, unit='Hz', low=1.0, high=20000.0,
              description='expected sample rate: a stamp step over 1.5 periods is a gap'),
    ParamSpec(name='queue_depth', default=1000, low=1, high=1000000,
              description='subscription history depth (reliable)'),
    ParamSpec(name='live_port', default=-1, low=-1, high=65535,
              description='composed --record only: serve the recorded topics to Foxglove '
                          '(WebSocket) from the writer process on this port (0 = a free one, '
                          'logged; -1 = off); with an empty output no bag is written'),
    ParamSpec(name='live_rate_hz', default=100.0, unit='Hz', low=0.0, high=100000.0,
              description='live_port: at most this many messages a second a topic, by their '
                          'stamps (0 = every one)'),
    ParamSpec(name='live_host', default='127.0.0.1',
              description='live_port: the address to serve on (0.0.0.0: every interface)'),
)


NODE_SPECS: dict[str, tuple[ParamSpec, ...]] = {
    'motor_driver': (*DRIVER_PARAMS, *RIG_PARAMS, *CANOPEN_PARAMS, *REALTIME_PARAMS),
    'torque_observer': (CHAIN_FILE_SPEC, *OBSERVER_PARAMS, *OBSERVER_NODE_PARAMS,
                        *REALTIME_PARAMS),
    'position_estimator': (CHAIN_FILE_SPEC, *ESTIMATOR_PARAMS, *ESTIMATOR_NODE_PARAMS,
                           *REALTIME_PARAMS, *MISMATCH_PARAMS),
    'controller': (CHAIN_FILE_SPEC, *CONTROLLER_PARAMS, *CONTROLLER_NODE_PARAMS,
                   *DELAY_COMPENSATION_PARAMS, *REALTIME_PARAMS),
    'bag_recorder': RECORDER_PARAMS,
}
"""What each node declares (current names; ``spec.aliases`` are accepted too)."""
