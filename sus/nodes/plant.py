"""The plant node: the 11-DOF vehicle stepped at 1 kHz, in real time or in lockstep.

It is the time master: it publishes /clock and stamps every state with the time the state
applies to, t_k = k / rate. The node wires the parts: the arbiter decides whose currents
each step applies and when the watchdog's fail-safe current takes over (sus.nodes.arbiter),
the pacers pace the steps (sus.nodes.pacing), and sus.nodes.plant_report says what
happened. docs/topics.md gives the contract.
"""

if __name__ == '__main__':
    # Before the imports below: a Ctrl-C during them ends the node quietly.
    from sus.nodes.entry import plant

    plant()

import os
import time

from nav_msgs.msg import Odometry
from rclpy.node import Node
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import Imu, JointState

from sus.config import ConfigError
from sus.nodes.arbiter import APPLIED, Arbiter
from sus.nodes.graph import refuse_another_run
from sus.nodes.interface import (
    COMMAND_READER_QOS,
    LOCKSTEP_QOS,
    ROAD_READER_QOS,
    UNKNOWN_NODE_NAME,
    WRITER_QOS,
    JointStateInput,
    Publications,
    subscribed,
)
from sus.nodes.main import run_node
from sus.nodes.pacing import DeadlinePacer, LockstepPacer, Spinner
from sus.nodes.parameters import NodeParameters
from sus.nodes.plant_messages import RoadSamples, StateMessages
from sus.nodes.plant_report import PlantReport
from sus.nodes.readers import OwnReaders, TakeWithWriter, writer_gid
from sus.nodes.realtime import freeze_heap, keep_cpus_awake, tune_process
from sus.nodes.sensing import SensorOutputs
from sus.topics import (
    ACK_PATIENCE_S,
    APPLIED_TOPIC,
    BODY_TOPIC,
    CLOCK_TOPIC,
    COMMAND_TOPIC,
    HANDSHAKE_RETRY_NS,
    IMU_TOPIC,
    NS_PER_S,
    ODOMETRY_TOPIC,
    ROAD_TOPIC,
    STATE_TOPICS,
    SUSPENSION_TOPIC,
    WHEEL_TOPIC,
)
from sus_plant import Plant, VehicleModel, VehicleParams, make_damper
from sus_plant.plant import step_ns

LOCKSTEP_ACK_PATIENCE_S = 120.0
# How long after a hand-over the plant looks whether the new owner has commanded: one that
# has not is warned of, once (a name no controller has, or one that starts later).
OWNER_SILENCE_S = 1.0
# A command whose writer the plant cannot name yet has it ask the graph again, at most this
# often (it also asks with the 1 Hz work).
WRITERS_REFRESH_NS = 100_000_000
_UNSEEN = object()   # a writer GID the plant has not learnt of


class PlantNode(Node):
    """Steps the vehicle, applying the latest valid damper command; publishes its sensors."""

    def __init__(self, argv=None):
        super().__init__('plant')
        created_ns = time.monotonic_ns()   # when it joined the graph
        params, publish_sensors = self._declare_parameters(argv)
        vehicle = params.build('vehicle', VehicleParams.from_params)
        damper = params.build('damper', make_damper)
        if self.fail_safe_A > damper.current_max_A:
            raise ConfigError(f'{params.source("fail_safe_current_A")}: fail_safe_current_A: '
                              f'must not exceed damper.current_max_A ({damper.current_max_A}), '
                              f'got {self.fail_safe_A}')
        self.step_ns = params.build('plant', lambda rate_hz, **_: step_ns(rate_hz))
        self.step_s = self.step_ns / NS_PER_S
        self.clock_period_steps = params.section('plant')['clock_period_steps']
        self.plant = params.build('plant', lambda substeps, **_: Plant(
            VehicleModel(vehicle, damper), None, self.step_s, substeps))
        self.n_steps = round(self.duration_s / self.step_s) if self.duration_s > 0.0 else None
        self.arbiter = Arbiter(self.step_ns, self.watchdog_steps, self.fail_safe_A,
                               damper.current_max_A, lockstep=self.mode == 'lockstep',
                               owner=self.owner, namespace=self.get_namespace())
        self.owner_check = self.create_timer(OWNER_SILENCE_S, self._check_owner_heard,
                                             autostart=False)
        params.watch_value('owner', _refuse_no_owner, self._hand_over)
        self.road, self.messages = RoadSamples(self.step_ns), StateMessages()
        if not self.run_id:   # started by hand
            refuse_another_run(self, 'plant', created_ns)
        self._make_topics(params, publish_sensors)
        self.report = PlantReport(self, self.publications.diagnostics, self.messages.stamp,
                                  self.mode, self.step_s, self.arbiter, run_id=self.run_id,
                                  learn_writers=self.learn_writers)

    def _declare_parameters(self, argv):
        params = NodeParameters(self, argv)
        for prefix in ('vehicle', 'damper', 'plant'):
            params.declare_section(prefix)
        own = params.declare_own('plant')
        self.mode = own.mode
        self.duration_s = own.duration_s
        self.command_timeout_ns = int(NS_PER_S * own.command_timeout_s)
        self.wait_for_controller = own.wait_for_controller
        self.wait_for_node = own.wait_for_node
        self.priority = own.realtime_priority
        self.watchdog_steps = own.watchdog_timeout_steps
        self.fail_safe_A = own.fail_safe_current_A
        self.owner = own.owner
        self.run_id = own.run_id
        return params, own.publish_sensors

    def _make_topics(self, params, publish_sensors):
        realtime = self.mode == 'realtime'
        # Counted, reported and acknowledged at the end; in lockstep a slow recorder may
        # still be far behind then.
        self.publications = Publications(
            self, ACK_PATIENCE_S if realtime else LOCKSTEP_ACK_PATIENCE_S,
            on_diagnostics_reader=lambda: self.report.new_reader())

        # Every writer keeps what a reliable reader that lags (a recorder) may still ask
        # for again; the loops read best effort and never wait for a resend.
        writer_qos = WRITER_QOS if realtime else LOCKSTEP_QOS

        def publisher(message_type, topic):
            return self.publications.track(self.create_publisher(
                message_type, topic, writer_qos))

        # Published each state in this order, controllers' first; /clock every
        # plant.clock_period_steps.
        def publishers(*topics):
            return tuple((publisher(message_type, topic), getattr(self.messages, name))
                         for message_type, topic, name in topics)

        state_frames = {SUSPENSION_TOPIC: 'suspension', BODY_TOPIC: 'body', WHEEL_TOPIC: 'wheel'}
        self.controllers_publishers = publishers(
            *((JointState, topic, state_frames[topic]) for topic in STATE_TOPICS))
        self.clock_pub = publisher(Clock, CLOCK_TOPIC)
        self.observers_publishers = publishers(
            (Imu, IMU_TOPIC, 'imu'), (Odometry, ODOMETRY_TOPIC, 'odometry'))
        self.applied_pub = publisher(JointState, APPLIED_TOPIC)
        # Not among the outputs a recorder waits for (sus up --record need not record them).
        self.sensor_outputs = SensorOutputs(
            self, params, self.plant, writer_qos) if publish_sensors else None
        # Taken by the loop, never waking the executor: in real time once a step
        # (take_inputs), in lockstep and while starting as they come (sus.nodes.pacing).
        self.commands, self.samples = JointStateInput(), JointStateInput()   # from bytes
        self.published_step = self.published_ns = 0   # the newest state out, when
        self.inputs = OwnReaders(self)
        # Each road sample and command with its writer: the road is the writer of the first
        # sample stepped on, a command the owner's only if its writer is the owner node's
        # (docs/topics.md, "Road" and "Controllers").
        self.take_with_writer = TakeWithWriter()
        self.road_writer = None
        self.road_readers = (self.inputs.add(JointState, ROAD_TOPIC, ROAD_READER_QOS,
                                             self.on_road, take=self.take_with_writer),)
        self.command_reader = self.inputs.add(JointState, COMMAND_TOPIC, COMMAND_READER_QOS,
                                              self.on_command, take=self.take_with_writer)
        self.command_topic = self.command_reader.topic_name
        # {writer GID: its node's full name, None while the graph does not name it}; the
        # writers of the graph's answer before last too, so that a writer that just left is
        # still named when its last commands are taken.
        self.writers, self._writers_before = {}, {}
        self._writers_asked_ns = -WRITERS_REFRESH_NS
        self.held = []   # (command, reception time, writer) of those answering the newest

    def destroy_node(self):
        self.inputs.destroy()   # out of the node's list: destroy_node would miss them
        self.take_with_writer.destroy()
        super().destroy_node()

    # Inputs ----------------------------------------------------------------------------

    def on_road(self, data, _, gid):
        # A second writer on the road topic is another run or a stray publisher: best
        # effort, it came in before the graph named it (up to a second), and the plant
        # stepped on its road.
        counters = self.report.counters
        if self.road_writer not in (None, gid):
            counters.road_foreign += 1
            return
        sample = self.samples.read(data)
        if sample is None or not self.road.offer(sample.stamp_ns, sample.names, sample.position):
            counters.road_rejected += 1
        else:
            self.road_writer = gid

    def on_command(self, data, info, gid):
        self._offer(self.commands.read(data), info['received_timestamp'], self.writer(gid))

    def _offer(self, command, received_ns, writer):
        arbiter = self.arbiter
        if command is None:
            arbiter.refuse('not a sensor_msgs/JointState (its bytes do not deserialize)')
        elif arbiter.offer(command.frame_id, command.stamp_ns, command.names, command.position,
                           command.effort, received_ns, writer) == APPLIED \
                and arbiter.latency_ns is not None:
            self.report.counters.answered(arbiter.latency_ns)

    # Command writers ---------------------------------------------------------------------

    def writer(self, gid):
        """The full name of the node whose writer ``gid`` sent a command, None if the graph
        does not name it (yet). A dictionary look-up; the graph is asked again, at most every
        WRITERS_REFRESH_NS, only for a writer not named yet."""
        name = self.writers.get(gid, _UNSEEN)
        if name is None or name is _UNSEEN:
            now = time.monotonic_ns()
            if now - self._writers_asked_ns < WRITERS_REFRESH_NS:
                return None
            self._writers_asked_ns = now
            self.writers = {**self.writers, **self._graph_writers()}
            name = self.writers.get(gid)
        return name

    def learn_writers(self):
        """The 1 Hz part: the command topic's writers as the graph gives them now (and at
        the call before, for a writer that just left)."""
        found = self._graph_writers()
        self.writers, self._writers_before = {**self._writers_before, **found}, found
        self._writers_asked_ns = time.monotonic_ns()

    def _graph_writers(self):
        found = {}
        for info in self.get_publishers_info_by_topic(self.command_topic):
            found[writer_gid(info.endpoint_gid)] = None if info.node_name == UNKNOWN_NODE_NAME \
                else f'{info.node_namespace.rstrip("/")}/{info.node_name}'
        return found

    def take_inputs(self):
        """Real time, state k out: the road samples and commands that came since the last
        step. A command answering state k itself is held until the next step: step k
        applies the newest answer to an earlier state, the one-step delay of real time."""
        self.inputs.serve(self.road_readers)
        if self.held:
            held, self.held = self.held, []
            for command, received_ns, writer in held:
                self._offer(command, received_ns, writer)
        newest_ns = self.published_step * self.step_ns
        take, reader = self.take_with_writer, self.command_reader
        while (taken := take(reader)) is not None:
            command = self.commands.read(taken[0])   # views on the bytes, which it keeps
            received_ns = taken[1]['received_timestamp']
            writer = self.writer(taken[2])
            if command is not None and command.stamp_ns == newest_ns:
                self.held.append((command, received_ns, writer))
            else:
                self._offer(command, received_ns, writer)

    # The loop --------------------------------------------------------------------------

    def run(self, executor):
        """Wait for the road (and a controller), then run until the duration or shutdown."""
        spinner = Spinner(executor, self.inputs)
        # A lockstep run's results are the same however it is scheduled, and it goes flat
        # out, spinning on its readers: at SCHED_FIFO it held a CPU from everything else.
        fifo = tune_process(self.priority if self.mode == 'realtime' else 0)
        if not self._start(spinner):
            return
        # Real time: the CPUs kept out of deep idle while the loop runs (released with the
        # file descriptor, at the run's end or the process's).
        awake = keep_cpus_awake() if fifo else None
        steps = f' for {self.n_steps} steps' if self.n_steps is not None else ''
        run = f', run {self.run_id}' if self.run_id else ''
        tuned = (', SCHED_FIFO' if fifo else '') + (', CPUs kept awake' if awake else '')
        self.get_logger().info(f'running in {self.mode} mode at {NS_PER_S / self.step_ns:g} '
                               f'Hz{tuned}{steps}{run}')
        pacer = DeadlinePacer(spinner, self.step_ns) if self.mode == 'realtime' \
            else LockstepPacer(spinner, self.command_timeout_ns, HANDSHAKE_RETRY_NS)
        freeze_heap()
        self.report.started_ns = time.monotonic_ns()
        try:
            pacer.run(self)
        finally:
            if awake is not None:
                os.close(awake)
        self.report.run_ended()

    def _start(self, spinner):
        """The handshake (docs/topics.md, "Modes"): wait for ``wait_for_node`` to subscribe,
        repeat /clock t_0 until the road answers, then state 0 until a controller does."""
        log, report = self.get_logger(), self.report.waiting
        if self.wait_for_node:
            log.info(f'waiting for {self.wait_for_node} to subscribe')
            outputs = [publisher for publisher, _ in (
                *self.controllers_publishers, *self.observers_publishers)]
            outputs += [self.clock_pub, self.applied_pub]
            if not spinner.repeat_until(lambda: all(
                    subscribed(self, p, self.wait_for_node) for p in outputs), HANDSHAKE_RETRY_NS):
                return False
        log.info(f'waiting for the road on {self.resolve_topic_name(ROAD_TOPIC)}')
        if not spinner.repeat_until(lambda: self.road.has(0), HANDSHAKE_RETRY_NS,
                                    self._publish_clock, report):
            return False
        self.road.advance(0)
        self.plant.reset(self.road.now)
        self.messages.fill(self.plant.outputs())
        self.messages.set_stamp(0)
        # A throw-away step, so the first timed one does not pay for numpy's first calls.
        Plant(self.plant.model, self.road.now, self.step_s, self.plant.substeps).step(
            self.arbiter.current, self.road.now)
        if not self.wait_for_controller:
            return True
        log.info(f'waiting for a controller on {self.resolve_topic_name(COMMAND_TOPIC)}')
        if not spinner.repeat_until(lambda: self.arbiter.command_step == 0, HANDSHAKE_RETRY_NS,
                                    self._state_0, report):
            return False
        report()
        self.report.start_run()
        return True

    def _state_0(self):
        self.publish_state(0)
        self.state_sent()

    # What the pacers call (sus.nodes.pacing) -----------------------------------------------

    def answered(self, k):
        """The command held answers state ``k``."""
        return self.arbiter.command_step == k

    def ready(self, k):
        """Lockstep: step k can be taken (its command and the road sample for t_{k+1} in)."""
        return self.commanded(k) and (k == self.n_steps or self.road.has(k + 1))

    def commanded(self, k):
        """Lockstep: the command answering state k is in."""
        return self.arbiter.command_step == k

    def acknowledged(self):
        """Lockstep: every reliable reader (a recorder) has all the plant published."""
        return self.publications.acknowledged()

    def ask_again(self, k):
        """Lockstep, step k still waiting: state k again if its command has not come, and
        the /clock tick that asked for the road sample at t_{k+1} if that has not; a loop
        reads best effort (sus.topics.LOOP_RELIABILITY), so either may have been lost."""
        if self.arbiter.command_step != k:
            for publisher, frame in self.controllers_publishers:
                publisher.publish(frame.data())
        if k != self.n_steps and not self.road.has(k + 1):
            clock = self.messages.clock
            clock.set_stamp((k - k % self.clock_period_steps) * self.step_ns)
            self._publish_clock()
            clock.set_stamp(k * self.step_ns)

    def publish_state(self, k):
        """Publish state k, the per-corner states first, as controllers wait for them, and
        /clock t_k if a tick is due; returns when the state went out (monotonic, ns). The
        arbiter learns of it from ``state_sent``. The messages hold state k, stamped, since
        the step before (``step``): stamping them here cost the state 7 us at the median
        and 28 us at the 99th percentile of a real-time run."""
        sent_ns = time.monotonic_ns()
        self.published_step = k
        self.published_ns = time.time_ns()   # the clock of DDS's reception times
        for publisher, frame in self.controllers_publishers:
            publisher.publish(frame.data())
        if k % self.clock_period_steps == 0:
            self._publish_clock()
        for publisher, frame in self.observers_publishers:
            publisher.publish(frame.data())
        if self.sensor_outputs is not None:
            self.sensor_outputs.publish(k)
        return sent_ns

    def state_sent(self):
        """Tell the arbiter the state last published is out: a command taken from now on
        may answer it. In real time the pacer tells it after taking the commands that came
        during the step before (``take_inputs``), as the arbiter counts their age."""
        self.arbiter.state_sent(self.published_step, self.published_ns)

    def _publish_clock(self):
        self.clock_pub.publish(self.messages.clock.data())

    def step(self, k):
        """Advance from t_k to t_{k+1} with the arbiter's currents and the road sample at
        t_{k+1}; damper/applied says what was applied. The messages then hold state k + 1,
        stamped t_{k+1}."""
        counters = self.report.counters
        if not self.road.advance(k + 1):
            counters.road_late += 1   # the last road sample is held
        current, source = self.arbiter.select(k)
        if counters.behind and self.arbiter.fail_safe_since is not None:
            counters.fail_safe_behind += 1
        self.messages.set_applied(current, source)
        self.applied_pub.publish(self.messages.applied.data())
        self.plant.step(current, self.road.now)
        self.messages.fill(self.plant.outputs())
        self.messages.set_stamp((k + 1) * self.step_ns)
        counters.stepped()
        if self.arbiter.events:
            self.report.events()

    # The owner -------------------------------------------------------------------------

    def _hand_over(self, owner):
        """The ``owner`` parameter set at run time: the arbiter hands the dampers over (a
        relative name is in the plant's namespace), and OWNER_SILENCE_S later the executor
        looks whether the new owner commanded (``_check_owner_heard``)."""
        self.arbiter.hand_over(owner)
        self.owner_check.reset()

    def _check_owner_heard(self):
        """Warn, once, if the owner has sent no valid command since it was handed the
        dampers (the arbiter notes it in the loop), saying if no node has its name; it is
        not refused: a controller may start after. A timer's callback, between steps."""
        self.owner_check.cancel()
        arbiter = self.arbiter
        if arbiter.owner_heard:
            return
        on_graph = {f'{namespace.rstrip("/")}/{name}'
                    for name, namespace in self.get_node_names_and_namespaces()}
        absent = '' if arbiter.owner in on_graph else 'is no node on the graph and '
        followed = 'the fail-safe current is applied' if arbiter.source is None \
            or arbiter.fail_safe_since is not None else f'{arbiter.source!r} keeps the dampers'
        self.get_logger().warning(
            f'owner {arbiter.owner!r} {absent}has sent no command in {OWNER_SILENCE_S:g} s: '
            f'{followed} until it does')


def _refuse_no_owner(owner):
    return '' if owner else 'name the controller to hand the dampers to'


def main(args=None):
    return run_node('plant', PlantNode, lambda node, executor: node.run(executor), args)
