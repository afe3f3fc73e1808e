"""The controller node: a semi-active law turning the plant's states into damper commands.

A lifecycle node. Configured, it holds its law and follows the states its law reads (with
``measurement:=sensors``, the plant's sensor topics through the estimator: sus.nodes.sensing);
active, it answers each state with one command, stamped with that state's stamp and naming
itself in ``header.frame_id``. It is woken by the last of its state topics the plant
publishes in a step (sus.topics.STATE_TOPICS) and takes the others from their readers:
one wake-up a state, not one a topic. Only an active controller publishes; the plant
applies its owner's commands (docs/topics.md, "Controllers").
"""

if __name__ == '__main__':
    # Before the imports below: a Ctrl-C during them ends the node quietly.
    from sus.nodes.entry import controller

    controller()

import time
from functools import partial

import numpy as np
from lifecycle_msgs.msg import State
from rclpy.lifecycle import LifecycleNode, TransitionCallbackReturn
from sensor_msgs.msg import JointState

from sus.cdr import joint_state_frame
from sus.config import ConfigError
from sus.nodes.graph import refuse_another_run
from sus.nodes.interface import (
    ANY_MODE_WRITER_QOS,
    STATE_READER_QOS,
    JointStateInput,
    Publications,
    subscribed,
)
from sus.nodes.main import run_node
from sus.nodes.pacing import SERVE_TIMEOUT_NS, Spinner
from sus.nodes.parameters import NodeParameters
from sus.nodes.quick_log import QuickLog
from sus.nodes.readers import OwnReaders
from sus.nodes.realtime import at_ordinary_priority, freeze_heap, tune_process
from sus.nodes.sensing import SensorInput
from sus.nodes.stopping import running
from sus.topics import (
    BODY_TOPIC,
    COMMAND_TOPIC,
    CORNER_NAMES,
    HANDSHAKE_RETRY_NS,
    STATE_TOPICS,
    SUSPENSION_TOPIC,
    WHEEL_TOPIC,
)
from sus_controller import LAWS, Command, Measurement, make_law
from sus_plant import N_CORNERS, VehicleParams, make_damper

# The (topic, JointState field) that carries each Measurement field (docs/topics.md).
FIELD_SOURCES = {
    'corner_displacement': (BODY_TOPIC, 'position'),
    'corner_velocity': (BODY_TOPIC, 'velocity'),
    'corner_acceleration': (BODY_TOPIC, 'effort'),
    'wheel_displacement': (WHEEL_TOPIC, 'position'),
    'wheel_velocity': (WHEEL_TOPIC, 'velocity'),
    'deflection': (SUSPENSION_TOPIC, 'position'),
    'deflection_rate': (SUSPENSION_TOPIC, 'velocity'),
}
SUCCESS = TransitionCallbackReturn.SUCCESS
# How long a state waits for a topic that has not brought it when the last one has: one
# that took another route (a link that reorders) comes at once; one lost on the way never
# does (the loops read best effort, sus.topics.LOOP_RELIABILITY), and waiting for it
# would hold the next states too.
CATCH_UP_NS = 1_000_000
# How long a finalized controller still answers its services before its process ends: the
# change_state answer reaches its caller, and one that asks the state next (`ros2 lifecycle
# get`, a lifecycle manager checking the transition) hears 'finalized', not silence.
FINALIZED_LINGER_NS = 1_000_000_000


class ControllerNode(LifecycleNode):
    """Runs the law chosen by ``law``; its gains can be changed while it runs."""

    def __init__(self, argv=None):
        super().__init__('controller')
        created_ns = time.monotonic_ns()   # when it joined the graph
        # rclpy lets a transition the current state does not have (a configure while active,
        # from `ros2 lifecycle set` or any process) raise out of the service: the node died.
        service = self._service_change_state
        service.callback = partial(self._refuse_unavailable, service.callback)
        params = NodeParameters(self, argv)
        own = params.declare_own('controller')
        self.law_name = own.law
        self.handover = own.handover
        self.initial_state = own.initial_state
        self.wait_for_node = own.wait_for_node
        self.priority = own.realtime_priority
        self.compute_delay_ns = int(1e9 * own.compute_delay_s)
        params.declare_section('damper')
        law = LAWS[self.law_name]
        if law.needs_vehicle:
            params.declare_section('vehicle')
        # The law's own parameters follow the damper (and the vehicle, if it needs it).
        params.declare_section(self.law_name)
        damper = params.build('damper', make_damper)
        vehicle = params.build('vehicle', VehicleParams.from_params) if law.needs_vehicle \
            else None
        self.params = params

        def build(values):
            return params.build(self.law_name, make_law, self.law_name, damper, vehicle,
                                values=values)

        self.build_law = build
        # Built here only to refuse bad gains at start-up, before any transition; the law
        # used is built by on_configure.
        build(params.section(self.law_name))
        params.watch(self.law_name, build, self._use_law)
        # {topic: [(JointState field, Measurement field)]} of what the law reads.
        self.sources = {}
        for field in law.reads:
            topic, message_field = FIELD_SOURCES[field]
            self.sources.setdefault(topic, []).append((message_field, field))
        # The topic whose state comes last: the one that wakes the controller.
        *self.taken_topics, self.woken_by = sorted(self.sources, key=STATE_TOPICS.index)
        self.sensing = SensorInput(params, self.law_name, law.reads) \
            if own.measurement == 'sensors' else None
        self.law = None
        if not own.run_id:   # started by hand
            refuse_another_run(self, 'controller', created_ns)
        self.publications = Publications(self)
        self.readers = OwnReaders(self)
        self.loop_log = QuickLog(self.get_logger())   # for what the loop says of a state

    def start(self):
        """Bring the node to ``initial_state``, as a lifecycle manager would."""
        if self.initial_state != 'unconfigured':
            self.trigger_configure()
        if self.initial_state == 'active':
            self.trigger_activate()

    # Lifecycle ---------------------------------------------------------------------------

    def _refuse_unavailable(self, change_state, request, response):
        """Answer ``request`` as ``change_state`` does if its transition is one of the
        current state's, else refuse it (success false), saying so."""
        asked = request.transition
        if not any(asked.label == label if asked.label else asked.id == transition_id
                   for transition_id, label, *_ in self._state_machine.available_transitions):
            self.get_logger().warning(
                f'refused lifecycle transition {asked.label or asked.id}: the '
                f'{self._state_machine.current_state[1]} state has no such transition')
            response.success = False
            return response
        return change_state(request, response)

    def on_configure(self, state):
        with at_ordinary_priority():   # configured while a plant runs (sus switch)
            self.law = self.build_law(self.params.section(self.law_name))
            # A throw-away update: loading the law's compiled kernel takes a few hundred
            # ms, which the first command after activation must not wait for.
            self.law.update(Measurement(**{field: np.zeros(N_CORNERS)
                                           for field in FIELD_SOURCES}))
        # Fields the law does not read stay NaN (see Measurement).
        self.measurement = Measurement()
        self.stamps = dict.fromkeys(self.sources, -1)
        self.answered = -1    # stamp [ns] of the last state answered
        self.asked_again = 0  # times it came again since, each long after the last
        self.asked_ns = 0     # when it last came again (monotonic)
        self.command = joint_state_frame(CORNER_NAMES, self.get_fully_qualified_name(),
                                         ('position', 'effort'))
        self.out = Command(current_A=self.command.views['position'],
                           force_N=self.command.views['effort'])
        self.publisher = self.publications.track(
            self.create_lifecycle_publisher(JointState, COMMAND_TOPIC, ANY_MODE_WRITER_QOS))
        # States are taken as bytes: an inactive controller keeps the newest and reads it
        # only when activated (reading each state cost a standby controller a fifth of a
        # core); the topics it is not woken by keep theirs in their readers.
        self.unread = None
        self.states = JointStateInput()
        self.taken = {}
        if self.sensing is not None:
            self.state_subscriptions = self.sensing.subscribe(self, self.on_estimate)
        else:
            self.taken = {topic: self.readers.add(JointState, topic, STATE_READER_QOS)
                          for topic in self.taken_topics}
            self.state_subscriptions = [self.create_subscription(
                JointState, self.woken_by, self.on_state, STATE_READER_QOS, raw=True)]
        self.get_logger().info(f'configured: {self.law_name}, handover {self.handover}')
        return super().on_configure(state)

    def on_activate(self, state):
        self.law.reset()
        if self.unread is not None:
            self._read_state(self.unread)
            self.unread = None
        result = super().on_activate(state)
        if self.handover == 'state':
            self._answer_newest()
        self.get_logger().info(f'active: commanding on '
                               f'{self.resolve_topic_name(COMMAND_TOPIC)}')
        return result

    def on_deactivate(self, state):
        self.get_logger().info('inactive')
        return super().on_deactivate(state)

    def on_cleanup(self, state):
        self._free()
        return super().on_cleanup(state)

    def on_shutdown(self, state):
        if self.law is not None:
            self._free()
        return super().on_shutdown(state)

    def finalized(self):
        """Whether a lifecycle shutdown took the node to its end state."""
        return self._state_machine.current_state[0] == State.PRIMARY_STATE_FINALIZED

    def destroy_node(self):
        self.readers.destroy()   # out of the node's list: destroy_node would miss them
        super().destroy_node()
        # rclpy's LifecycleNode leaves its state machine, and through it the node and the
        # DDS participant, alive until the process exits. There Fast DDS deleted the
        # participant while the participant's listener thread still ran: glibc found the
        # heap corrupted and aborted the process, in about one run of 15.
        self._state_machine.destroy_when_not_in_use()

    def _free(self):
        for subscription in self.state_subscriptions:
            self.destroy_subscription(subscription)
        self.readers.destroy()
        self.destroy_lifecycle_publisher(self.publications.forget(self.publisher))
        self.state_subscriptions = []
        self.law = None

    # Commands ----------------------------------------------------------------------------

    def _use_law(self, law):
        if self.law is not None:
            self.law = law
        self.get_logger().info(f'{self.law_name} parameters changed')

    def on_state(self, data):
        """A state's bytes on the topic that wakes the controller: read with the other
        topics' and answered when active, else kept, the newest only, for the handover
        'state' to answer at activation."""
        if not self.publisher.is_activated:
            self.unread = data
            return
        if self._read_state(data):
            self._answer_newest()

    def _read_state(self, data):
        """Read ``data`` (on the topic that wakes the controller), then the newest state of
        each other topic, waiting up to CATCH_UP_NS for those that have not brought its
        stamp yet (not for one that brought bytes that are no state); False if ``data``
        could not be read."""
        if not self._read(self.woken_by, data):
            return False
        stamp_ns = self.stamps[self.woken_by]
        end_ns = time.monotonic_ns() + CATCH_UP_NS
        pending = self.taken_topics
        while pending:
            for topic in pending:
                newest = self.readers.newest(self.taken[topic])
                if newest is not None and not self._read(topic, newest):
                    return True   # a stray publisher's bytes: no state is coming to wait for
            pending = [topic for topic in pending if self.stamps[topic] < stamp_ns]
            remaining_ns = end_ns - time.monotonic_ns()
            if pending and (remaining_ns <= 0 or not self.readers.wait(
                    remaining_ns, [self.taken[topic] for topic in pending])):
                break
        return True

    def _read(self, topic, data):
        """Take the fields the law reads from a state's bytes on ``topic``; False if they
        are not a JointState's (a stray publisher of bytes) or it has not the corners in
        order."""
        state = self.states.read(data)
        if state is None:
            self.loop_log.warning(f'ignoring a state on {topic} that is not a JointState',
                                  throttle_duration_sec=1.0)
            return False
        fields = self.sources[topic]
        if state.names != CORNER_NAMES or any(
                len(getattr(state, source)) != N_CORNERS for source, _ in fields):
            self.loop_log.warning(
                f'ignoring a state on {topic} without the {N_CORNERS} corners in order '
                f'in {", ".join(source for source, _ in fields)}', throttle_duration_sec=1.0)
            return False
        for source, field in fields:
            getattr(self.measurement, field)[:] = getattr(state, source)
        self.stamps[topic] = state.stamp_ns
        return True

    def on_estimate(self, measurement, stamp_ns):
        """Sensor mode: the estimate at ``stamp_ns`` stands for every field the law reads."""
        self.measurement = measurement
        for field in self.stamps:
            self.stamps[field] = stamp_ns
        if self.publisher.is_activated:
            self._answer_newest()

    def _answer_newest(self):
        """Answer the newest state once every topic the law reads has brought it."""
        stamp_ns = self.stamps[self.woken_by]
        if stamp_ns < 0:
            return   # nothing yet
        if stamp_ns == self.answered:
            # State 0 repeated while the plant waits to start, or the run's first state.
            # Asked twice more, each long after the last (a state comes on several topics
            # at once), the plant never got the answer (a reader not yet matched, a lost
            # packet): the same answer goes again, not a new one from the law.
            now = time.monotonic_ns()
            if now - self.asked_ns >= HANDSHAKE_RETRY_NS // 2:
                self.asked_again, self.asked_ns = self.asked_again + 1, now
                if self.asked_again == 2:
                    self.publisher.publish(self.command.data())
                    self.asked_again = 0
            return
        if self.wait_for_node:
            # The plant repeats state 0 until answered: nothing is lost by waiting.
            if not subscribed(self, self.publisher, self.wait_for_node):
                return
            self.wait_for_node = ''
        for other in self.stamps.values():
            if other != stamp_ns:
                return
        if stamp_ns < self.answered:
            self.law.reset()   # time went back: a new run
        self.law.update(self.measurement, self.out)   # into the command's bytes
        end = time.monotonic_ns() + self.compute_delay_ns
        while time.monotonic_ns() < end:   # emulated compute: the CPU stays busy
            pass
        self.command.set_stamp(stamp_ns)
        self.publisher.publish(self.command.data())
        self.answered, self.asked_ns, self.asked_again = stamp_ns, time.monotonic_ns(), 0


def run(node, executor):
    # Its start (the law's kernel loaded, the heap frozen) at ordinary priority: at
    # SCHED_FIFO, beside a running plant, it stalled the plant's loop 100 ms.
    node.start()
    if node.initial_state != 'unconfigured' and node.law is None:
        raise ConfigError(f'{node.law_name}: configuring failed, see the log above')
    freeze_heap()
    tune_process(node.priority)
    # A managed node ends once finalized, as ROS 2 means it to (a lifecycle manager's
    # shutdown): its end-of-run report and acknowledgements follow (run_node).
    spinner = Spinner(executor)
    if spinner.repeat_until(node.finalized, SERVE_TIMEOUT_NS):
        node.get_logger().info(f'finalized by a lifecycle shutdown: ending in '
                               f'{FINALIZED_LINGER_NS / 1e9:g} s')
        spinner.spin_for(FINALIZED_LINGER_NS, lambda: not running())


def main(args=None):
    return run_node('controller', ControllerNode, run, args)
