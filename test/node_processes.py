"""Helpers of the node tests: node processes on an isolated ROS domain, and a recorder.

Every process runs with localhost-only discovery and the test's own ROS_DOMAIN_ID, and is
stopped by its PID: SIGINT, then SIGKILL if it has not ended within a timeout.
"""

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from sus.diagnostics import StatusWatcher
from sus.topics import DIAGNOSTICS_TOPIC, PLANT_NODE, parse, resolved

STOP_TIMEOUT_S = 20.0   # longer than a node waits for acknowledgements at its end


def ros_environment(domain_id):
    env = dict(os.environ)
    env['ROS_DOMAIN_ID'] = str(domain_id)
    env['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    env.pop('ROS_LOCALHOST_ONLY', None)
    env['PYTHONUNBUFFERED'] = '1'
    return env


class NodeProcess:
    """One node (``python -m sus.nodes.<node>``) with stdout and stderr captured to files.

    ``prefix``: words before the command (e.g. ``ip netns exec NAME``, which execs it, so
    that the PID is the node's); ``env``: variables that override the ROS environment.
    """

    def __init__(self, node, domain_id, ros_args, log_dir, prefix=(), env=None):
        self.name = node
        self.log = log_dir / f'{node}-{os.getpid()}-{time.monotonic_ns()}.log'
        self._file = open(self.log, 'w')
        command = [*prefix, sys.executable, '-m', f'sus.nodes.{node}', '--ros-args',
                   *ros_args]
        self.process = subprocess.Popen(command, env={**ros_environment(domain_id),
                                                      **(env or {})},
                                        stdout=self._file, stderr=subprocess.STDOUT,
                                        start_new_session=True)

    def wait(self, timeout):
        try:
            return self.process.wait(timeout)
        except subprocess.TimeoutExpired:
            pytest.fail(f'{self.name} did not end within {timeout} s:\n{self.output()}')

    def stop(self):
        if self.process.poll() is None:
            self.process.send_signal(signal.SIGINT)
            try:
                self.process.wait(STOP_TIMEOUT_S)
            except subprocess.TimeoutExpired:
                self.process.kill()
                self.process.wait()
        self._file.close()
        return self.process.returncode

    def output(self):
        self._file.flush()
        return self.log.read_text()


#: The run a test's nodes belong to, as sus up names its runs: each test has a domain of its
#: own, as a tool's run has, so its nodes need not look for another run before they start
#: (a second each; sus.nodes.graph.refuse_another_run).
TEST_RUN_ID = 'test'


@pytest.fixture
def start_node(tmp_path):
    """start_node(node, domain_id, *ros_args, prefix=(), env=None, run_id=TEST_RUN_ID) ->
    NodeProcess; all are stopped at the end. ``run_id=None``: a node started by hand.
    """
    started = []

    def start(node, domain_id, *ros_args, prefix=(), env=None, run_id=TEST_RUN_ID):
        if run_id is not None:
            ros_args = [*ros_args, '-p', f'run_id:={run_id}']
        process = NodeProcess(node, domain_id, list(ros_args), tmp_path, prefix, env)
        started.append(process)
        return process

    yield start
    for process in reversed(started):
        process.stop()


# The goal is a swap gap of at most one step (benchmarks/swap.py measures it); a timed test
# asserts only a wide margin, which a co-tenant stalling this machine for tens of ms keeps.
GAP_LIMIT_STEPS = 100


def swap_gap_problem(gap, before, status):
    """Why a swap's gap of ``gap`` steps, ``before`` of them before the new controller's
    first command, is outside the margin; '' if it is not, or if the machine did not keep
    the run in real time (``status``, the plant's last ControllerStatus, counts fail-safe
    events or late commands): a controller starved of CPU makes any gap, no swap's fault.
    """
    if status.fail_safe_events or status.commands_late:
        return ''
    # From the new controller's first command on; in all, unless the outgoing one fell
    # behind before it.
    if gap - before <= GAP_LIMIT_STEPS and (before or gap <= GAP_LIMIT_STEPS):
        return ''
    return f'swap gap {gap} steps, {before} before the first command'


class Recorder:
    """A node in this test process that keeps every message of the topics it is given.

    Subscriptions are raw (serialized bytes) with a deep reliable queue, so that it keeps up
    with a fast lockstep run; messages are deserialized by ``messages``.
    """

    def __init__(self, domain_id, topics, name='recorder'):
        import rclpy
        from rclpy.experimental import EventsExecutor
        from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy

        os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
        self.context = rclpy.Context()
        rclpy.init(context=self.context, domain_id=domain_id)
        self.node = rclpy.create_node(name, context=self.context)
        self.executor = EventsExecutor(context=self.context)
        self.executor.add_node(self.node)
        qos = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10000,
                         reliability=ReliabilityPolicy.RELIABLE)
        self.types = dict(topics)
        self.raw = {topic: [] for topic in self.types}
        self.arrivals = {topic: [] for topic in self.types}
        for topic, message_type in self.types.items():
            self.node.create_subscription(
                message_type, topic, lambda data, topic=topic: self._keep(topic, data), qos,
                raw=True)

    def _keep(self, topic, data):
        self.raw[topic].append(data)
        self.arrivals[topic].append(time.monotonic())

    def spin_until(self, done, timeout):
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            self.executor.spin_once(timeout_sec=0.01)
            if done():
                return True
        return False

    def call(self, client, request, timeout=10.0, attempts=1):
        """The answer of service ``client`` to ``request``, or None. Each attempt sends the
        request and waits ``timeout``: a service drops its answers until it has matched this
        node's reply reader (Fast DDS's rmw waits 100 ms for the match), so a request that
        may be sent twice is worth more than one attempt.
        """
        for _ in range(attempts):
            future = client.call_async(request)
            if self.spin_until(future.done, timeout):
                return future.result()
            client.remove_pending_request(future)
        return None

    def wait_for_publishers(self, topics, timeout=30.0):
        """Wait until every topic of ``topics`` has a publisher this node has discovered."""
        if not self.spin_until(lambda: all(self.node.count_publishers(topic) for topic in topics),
                               timeout):
            pytest.fail(f'no publisher discovered within {timeout} s on some of {topics}')

    def spin_while(self, process, timeout):
        """Record until ``process`` (a NodeProcess) ends; its return code."""
        self.spin_until(lambda: process.process.poll() is not None, timeout)
        return process.wait(1.0)

    def wait_for_all_published(self, node, topics, timeout=10.0):
        """Record until this recorder holds every message ``node`` published on ``topics``,
        as the node reported at its end on /diagnostics, or for ``timeout``; True if it does.

        A recorder in the test process, at ordinary priority, lags the real-time nodes, by
        seconds under load: the writers that keep samples for it (not the real-time states,
        which keep the newest only) bring what it missed, but not what they published before
        they matched it, which a starved recorder's discovery can delay.
        """
        from rclpy.serialization import deserialize_message

        watcher = StatusWatcher()   # the node's report, once it has come
        looked_at = 0    # /diagnostics messages looked at for it

        def complete():
            nonlocal looked_at
            diagnostics = self.raw[DIAGNOSTICS_TOPIC]
            for data in diagnostics[looked_at:]:
                watcher.feed(deserialize_message(data, self.types[DIAGNOSTICS_TOPIC]))
            looked_at = len(diagnostics)
            report = watcher.published.get(node)
            return report is not None and all(
                len(self.raw[topic]) >= report.counts[resolved(topic)] for topic in topics)

        return self.spin_until(complete, timeout)

    def messages(self, topic):
        from rclpy.serialization import deserialize_message
        return [deserialize_message(data, self.types[topic]) for data in self.raw[topic]]

    def by_step(self, topic, step_ns=1_000_000):
        """{step k: message} of ``topic`` (the last one per stamp)."""
        return {(m.header.stamp.sec * 1_000_000_000 + m.header.stamp.nanosec) // step_ns: m
                for m in self.messages(topic)}

    def close(self):
        import rclpy
        self.executor.shutdown()
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.context)


@pytest.fixture
def recorder():
    """recorder(domain_id, {topic: type}) -> Recorder; closed at the end."""
    made = []

    def make(domain_id, topics, name='recorder'):
        made.append(Recorder(domain_id, topics, name))
        return made[-1]

    yield make
    for each in made:
        each.close()


def plant_statuses(record, kind):
    """[the plant's statuses of ``kind``] (sus.topics.LoopStatus, ControllerStatus) on
    /diagnostics, in order."""
    statuses = (parse(status) for message in record.messages(DIAGNOSTICS_TOPIC)
                for status in message.status)
    return [status for status in statuses
            if isinstance(status, kind) and status.node == PLANT_NODE]


def next_plant_status(record, kind, timeout_s=10.0):
    """The plant's first status of ``kind`` published from now on, or None after
    ``timeout_s``. The road's statuses and the plant's of the other kind share
    /diagnostics: a count of its messages says nothing of which came."""
    record.raw[DIAGNOSTICS_TOPIC].clear()
    record.spin_until(lambda: plant_statuses(record, kind), timeout_s)
    statuses = plant_statuses(record, kind)
    return statuses[0] if statuses else None


def series(messages, n_samples, field):
    """(n_samples, 8) array of ``field`` of per-step JointStates {k: message}."""
    return np.array([list(getattr(messages[k], field)) for k in range(n_samples)])


def node_processes(domain_id, recorder=False):
    """PIDs of the sus node processes (or of the recorder) running on ROS domain
    ``domain_id``."""
    found = []
    for entry in Path('/proc').iterdir():
        try:
            command = (entry / 'cmdline').read_bytes().split(b'\0')
            environment = (entry / 'environ').read_bytes().split(b'\0')
        except OSError:
            continue   # not a process, or it ended meanwhile
        ours = command[2:4] == [b'sus.cli.main', b'record'] if recorder \
            else any(word.startswith(b'sus.nodes.') for word in command)
        if ours and f'ROS_DOMAIN_ID={domain_id}'.encode() in environment:
            found.append(int(entry.name))
    return found
