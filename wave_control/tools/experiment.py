# Copyright 2026 wave_control maintainers
# SPDX-License-Identifier: Apache-2.0
"""
``python -m wave_control experiment CONFIG --out DIR``: the real thing, one process a node.

Starts ``bag_recorder``, ``torque_observer``, ``position_estimator``, ``controller`` and
``motor_driver`` through their installed executables with ``--ros-args --params-file``, on a
private ``ROS_DOMAIN_ID`` with localhost-only discovery; waits until every publisher and
subscription of the contract is matched; runs the phases (impulse test in ``hold``,
identification, estimator reload, closed loop, load change); stops everything (SIGINT, then
SIGKILL for whatever does not stop); analyses the bag and prints a summary.

In ``lockstep`` the driver pauses at every event time (its ``pause_at_s``), the event is
applied through parameter services, and the run goes on: the result is the same as
``simulate`` of the same file. In ``realtime`` events are applied when the motor stamps pass
their time.
"""

from __future__ import annotations

import math
import os
from pathlib import Path
import random
import shutil
import signal
import subprocess
import sys
import time
from typing import Any

import numpy as np
import yaml

from wave_control.core.errors import WaveControlError
from wave_control.io.experiment_config import Event, ExperimentConfig, load_experiment
from wave_control.io.yaml_params import ros_parameter_file
from wave_control.tools._ros import ToolNode

STOP_ORDER = ('motor_driver', 'controller', 'position_estimator', 'torque_observer',
              'bag_recorder')


class ExperimentError(WaveControlError):
    """The experiment could not run to its end."""


def executable(name: str) -> str:
    """Return the installed executable of a node (console script or colcon's lib/wave_control)."""
    found = shutil.which(name) or shutil.which(name, path=str(Path(sys.executable).parent))
    if found is None:
        raise ExperimentError(f"executable '{name}' not found: install the package "
                              '(pip install -e . or colcon build and source install/setup.bash)')
    return found


class Graph:
    """The node processes of one experiment, their logs and parameter files."""

    def __init__(self, out: Path, env: dict[str, str]) -> None:
        self.out, self.env = out, env
        self.processes: dict[str, subprocess.Popen] = {}
        self._logs: dict[str, Any] = {}
        (out / 'params').mkdir(parents=True, exist_ok=True)
        (out / 'logs').mkdir(parents=True, exist_ok=True)
        for old in (out / 'logs').glob('*.log'):
            old.unlink()

    def start(self, node: str, params: dict[str, Any]) -> None:
        """Start ``node`` with its parameter file."""
        path = self.out / 'params' / f'{node}.yaml'
        path.write_text(yaml.safe_dump(ros_parameter_file(node, params), sort_keys=False))
        previous = self._logs.get(node)
        if previous is not None:
            previous.close()
        # A restarted node appends to its log.
        log = open(self.out / 'logs' / f'{node}.log', 'ab')  # noqa: SIM115 - closed in stop
        self._logs[node] = log
        self.processes[node] = subprocess.Popen(
            [executable(node), '--ros-args', '--params-file', str(path)], env=self.env,
            stdout=log, stderr=subprocess.STDOUT)

    def kill(self, node: str) -> None:
        """SIGKILL ``node`` (fault injection) and reap it."""
        process = self.processes[node]
        process.kill()
        process.wait(timeout=10)

    def check_alive(self) -> None:
        """Raise if any node has exited on its own."""
        for node, process in self.processes.items():
            if process.poll() is not None and node != 'motor_driver':
                tail = (self.out / 'logs' / f'{node}.log').read_text(errors='replace')[-800:]
                raise ExperimentError(f'{node} exited with code {process.returncode}:\n{tail}')

    def stop(self) -> dict[str, int | None]:
        """SIGINT in order, SIGKILL after 10 s; returns the exit codes."""
        codes: dict[str, int | None] = {}
        for node in STOP_ORDER:
            process = self.processes.get(node)
            if process is None:
                continue
            if process.poll() is None:
                process.send_signal(signal.SIGINT)
                try:
                    process.wait(timeout=10)
                except subprocess.TimeoutExpired:
                    process.kill()
                    process.wait(timeout=5)
            codes[node] = process.returncode
            self._logs[node].close()
        return codes


class Conductor(ToolNode):
    """The experiment's own ROS node: watches the samples, sets parameters at events."""

    def __init__(self, period_ns: int) -> None:
        from rclpy.qos import QoSProfile, ReliabilityPolicy
        from sensor_msgs.msg import JointState
        from std_msgs.msg import Float64MultiArray

        super().__init__('wave_control_experiment')
        self.period_ns = period_ns
        self.tau_hat: list[tuple[int, float]] = []
        self.origin_ns: int | None = None  # stamp of the first sample (0 in lockstep)
        self.last_sample = -1
        qos = QoSProfile(depth=10000, reliability=ReliabilityPolicy.RELIABLE)
        self.node.create_subscription(JointState, 'observer/joint_states', self._on_observer,
                                      qos)
        self.node.create_subscription(JointState, 'motor/joint_states', self._on_motor, qos)
        self._clients: dict[str, Any] = {}
        self.ready: set[str] = set()
        self.paused_at_ns = -1
        from diagnostic_msgs.msg import DiagnosticArray

        self.node.create_subscription(DiagnosticArray, '/diagnostics', self._on_diagnostics, 100)
        self._reference = self.node.create_publisher(Float64MultiArray, 'controller/reference',
                                                     qos)

    def publish_reference(self, value: float) -> None:
        """Publish the reference on its topic (the recorder keeps it for analysis)."""
        from std_msgs.msg import Float64MultiArray

        self._reference.publish(Float64MultiArray(data=[value]))

    def _on_diagnostics(self, msg) -> None:
        for status in msg.status:
            name = status.name.rsplit('/', 1)[-1]
            self.ready.add(name)
            if name == 'motor_driver':
                for kv in status.values:
                    if kv.key == 'paused_at_ns':
                        self.paused_at_ns = int(kv.value)

    def _stamp(self, msg) -> int:
        stamp = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
        if self.origin_ns is None:
            self.origin_ns = stamp
        return stamp - self.origin_ns

    def _on_observer(self, msg) -> None:
        self.tau_hat.append((self._stamp(msg), msg.effort[0]))

    def _on_motor(self, msg) -> None:
        self.last_sample = max(self.last_sample, self._stamp(msg) // self.period_ns)

    def impulse_record(self, until_s: float, *, exact: bool) -> np.ndarray:
        """τ̂ of the samples stamped before ``until_s`` (all of them when ``exact``)."""
        until = round(until_s * 1e9)
        rows = sorted(r for r in self.tau_hat if r[0] < until)
        expected = math.ceil(until / self.period_ns)
        if exact and [r[0] for r in rows] != [k * self.period_ns for k in range(expected)]:
            raise ExperimentError(f'{expected - len(rows)} observer samples of the impulse '
                                  'test missed')
        if len(rows) < 0.9 * expected:
            raise ExperimentError(f'only {len(rows)} of {expected} impulse-test samples seen')
        return np.array([value for _, value in rows])

    def spin_until(self, done, timeout: float, graph: Graph | None = None) -> bool:
        """Spin until ``done()`` (True) or the timeout (False), checking ``graph`` is alive."""
        return super().spin_until(done, timeout,
                                  each=graph.check_alive if graph is not None else None)

    def connect(self, node: str) -> Any:
        """Return the parameter client of ``node``, its service found (call before the run)."""
        from rcl_interfaces.srv import SetParameters

        client = self._clients.get(node)
        if client is None:
            client = self.node.create_client(SetParameters, f'/{node}/set_parameters')
            self._clients[node] = client
        if not self.spin_until(client.service_is_ready, 20.0):
            raise ExperimentError(f'{node} offers no parameter service')
        return client

    def set_parameters(self, node: str, values: dict[str, Any]) -> None:
        """Set parameters on a node and wait for the answer; raise if refused."""
        from rcl_interfaces.srv import SetParameters
        from rclpy.parameter import Parameter

        client = self.connect(node)
        request = SetParameters.Request(parameters=[
            Parameter(name, value=value).to_parameter_msg() for name, value in values.items()])
        future = client.call_async(request)
        if not self.spin_until(future.done, 10.0):
            raise ExperimentError(f'{node} did not answer set_parameters {sorted(values)}')
        for name, result in zip(values, future.result().results, strict=True):
            if not result.successful:
                raise ExperimentError(f'{node} refused {name}: {result.reason}')


CONTRACT_EDGES = (  # topic, publishers, subscriptions (the recorder included)
    ('/motor/joint_states', 1, 4), ('/encoders/joint_states', 1, 1),
    ('/observer/joint_states', 1, 4), ('/estimator/joint_states', 1, 2),
    ('/estimator/modal_torques', 1, 1), ('/motor/effort_command', 1, 2),
)


def _graph_matched(conductor: Conductor) -> bool:
    node = conductor.node
    return all(node.count_publishers(topic) >= pubs and node.count_subscribers(topic) >= subs
               for topic, pubs, subs in CONTRACT_EDGES)


_LAST_PROGRESS = [0.0]


def _progress(now_s: float, total_s: float, label: str, *, force: bool = False) -> None:
    if not force and time.monotonic() - _LAST_PROGRESS[0] < 0.25:
        return
    _LAST_PROGRESS[0] = time.monotonic()
    width = 30
    done = min(1.0, now_s / total_s) if total_s > 0 else 1.0
    bar = '#' * int(done * width) + '.' * (width - int(done * width))
    print(f'\r[{bar}] {done * 100:5.1f} %  t = {now_s:6.2f} / {total_s:.2f} s  {label:<24}',
          end='', file=sys.stderr, flush=True)


def apply_event(event: Event, conductor: Conductor, config: ExperimentConfig, out: Path) -> str:
    """Carry one event out on the running graph; returns a label for the progress bar."""
    from wave_control.core.estimators import EstimatorConfig
    from wave_control.core.observer import ObserverConfig
    from wave_control.tools.experiment_batch import impulse_identification, write_identification

    if event.kind == 'mode':
        conductor.set_parameters('controller', {'mode': event.data['mode']})
        return f"mode {event.data['mode']}"
    if event.kind == 'reference':
        conductor.set_parameters('controller', {'reference_m': event.data['reference_m']})
        conductor.publish_reference(event.data['reference_m'])  # recorded; same value
        return f"reference {event.data['reference_m']:g} m"
    if event.kind == 'load':
        conductor.set_parameters('motor_driver',
                                 {'plant.chain.load_masses_kg': event.data['rig_loads_kg']})
        masses = event.data['estimator_masses_kg']
        if masses is not None:
            conductor.set_parameters('position_estimator', {'chain.masses_kg': masses})
            conductor.set_parameters('controller', {'chain.masses_kg': masses})
        return 'load change'
    if event.kind == 'identify':
        tau = conductor.impulse_record(event.time_s, exact=config.mode == 'lockstep')
        model = config.model_values()
        estimator = EstimatorConfig.from_values(model['position_estimator'])
        result = impulse_identification(config, tau, event, model['position_estimator'])
        path = write_identification(result, out, estimator,
                                    ObserverConfig.from_values(model['torque_observer']))
        conductor.set_parameters('position_estimator', {'chain_file': str(path)})
        conductor.set_parameters('controller', {'chain_file': str(path)})
        return 'identified, estimator and controller reloaded'
    return event.kind


def run_experiment(config_path: Path | str, out_dir: Path | str, *, mode: str | None = None,
                   progress: bool = True) -> dict[str, Any]:
    """Run an experiment file on a live graph; returns the analysis metrics."""
    from dataclasses import replace

    config = load_experiment(config_path)
    if mode is not None:
        config = replace(config, mode=mode)
    out = Path(out_dir)
    if (out / 'bag').exists():
        shutil.rmtree(out / 'bag')
    out.mkdir(parents=True, exist_ok=True)
    domain = str(random.Random(os.getpid() ^ time.time_ns()).randint(1, 100))
    env = {**os.environ, 'ROS_DOMAIN_ID': domain, 'ROS_AUTOMATIC_DISCOVERY_RANGE': 'LOCALHOST'}
    os.environ.update({'ROS_DOMAIN_ID': domain, 'ROS_AUTOMATIC_DISCOVERY_RANGE': 'LOCALHOST'})
    driver_params = config.node_params('motor_driver')
    rate = float(driver_params.get('rate_hz', 1000.0))
    period_ns = round(1e9 / rate)
    boundaries = sorted({e.time_s for e in config.events if e.time_s > 0.0})
    graph = Graph(out, env)
    conductor = Conductor(period_ns)
    started = time.monotonic()
    try:
        graph.start('bag_recorder', {**config.node_params('bag_recorder'),
                                     'output': str(out / 'bag'), 'storage': config.storage,
                                     'rate_hz': rate})
        for node in ('torque_observer', 'position_estimator', 'controller'):
            graph.start(node, config.node_params(node))
        # Every node fully constructed (its first /diagnostics) before the driver starts.
        nodes = {'bag_recorder', 'torque_observer', 'position_estimator', 'controller'}
        if not conductor.spin_until(lambda: nodes <= conductor.ready, 60.0, graph):
            raise ExperimentError('the nodes did not come up within 60 s (see logs/): '
                                  f'missing {sorted(nodes - conductor.ready)}')
        graph.start('motor_driver', {
            **driver_params, 'mode': config.mode, 'start_min_subscribers': 4,
            'pause_at_s': boundaries[0] if config.mode == 'lockstep' else 0.0,
            # realtime: a margin, the experiment stops the graph itself at the end
            'duration_s': config.duration_s + 5.0 if config.mode == 'realtime' else 0.0})
        if not conductor.spin_until(lambda: _graph_matched(conductor), 60.0, graph):
            raise ExperimentError('the contract topics did not all match within 60 s')
        for node in ('motor_driver', 'controller', 'position_estimator'):
            conductor.connect(node)
        pending = [e for e in config.events if e.time_s > 0.0]
        label = 'running'
        for index, boundary in enumerate(boundaries):
            last = math.ceil(boundary * 1e9 / period_ns - 1e-9) - 1

            def reached(last: int = last, label: str = label) -> bool:
                if progress:
                    _progress(max(0, conductor.last_sample) * period_ns * 1e-9,
                              config.duration_s, label)
                if config.mode == 'lockstep':  # the driver itself says it holds there
                    return conductor.paused_at_ns == (last + 1) * period_ns
                return conductor.last_sample >= last

            if not conductor.spin_until(reached, 120.0 + boundary * 10.0, graph):
                raise ExperimentError(f'the run stalled before t = {boundary:g} s')
            for event in [e for e in pending if e.time_s == boundary]:
                pending.remove(event)
                label = apply_event(event, conductor, config, out)
            if config.mode == 'lockstep' and index + 1 < len(boundaries):
                conductor.set_parameters('motor_driver', {'pause_at_s': boundaries[index + 1]})
        if progress:
            _progress(config.duration_s, config.duration_s, 'done', force=True)
            print(file=sys.stderr)
        conductor.spin_until(lambda: False, 0.5)
    finally:
        codes = graph.stop()
        conductor.close()
    bad = {node: code for node, code in codes.items() if code not in (0, None, -2)}
    if bad:
        raise ExperimentError(f'nodes exited badly: {bad} (see {out}/logs)')
    from wave_control.tools.analyze import analyze

    identified = out / 'identified.json'
    metrics = analyze(out / 'bag', out, identification=str(identified)
                      if identified.is_file() else None)
    metrics['experiment'] = {'name': config.name, 'mode': config.mode,
                             'wall_time_s': time.monotonic() - started,
                             'exit_codes': codes}
    import json

    (out / 'metrics.json').write_text(json.dumps(metrics, indent=2) + '\n', encoding='utf-8')
    return metrics
