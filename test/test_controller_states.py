"""States from the controller's side: it is woken by the last topic the plant publishes of
those its law reads and takes the others from their readers; one that has not brought the
state yet is waited for, a while. And the handshake: state 0, repeated while the plant
waits for its answer, is answered once, and again only when the plant still asks twice
long after the answer went out (it never got it), with the same command."""

import threading
import time

import pytest

from sus.topics import CORNER_NAMES, HANDSHAKE_RETRY_NS, STATE_TOPICS

DOMAIN_ID = 222


@pytest.fixture
def controller(request):
    import rclpy

    from sus.nodes.controller import ControllerNode

    # A namespace of its own: the readers of an earlier test's controller may live on.
    argv = ['controller', '--ros-args', '-p', 'realtime_priority:=0',
            '-p', 'law:=continuous_skyhook', '-r', f'__ns:=/{request.node.name}']
    rclpy.init(args=argv, domain_id=DOMAIN_ID)
    node = ControllerNode(argv)
    node.start()
    yield node
    node.destroy_node()
    rclpy.try_shutdown()


def state(stamp_ns):
    """A JointState's bytes at ``stamp_ns``."""
    from rclpy.serialization import serialize_message
    from sensor_msgs.msg import JointState

    message = JointState(name=list(CORNER_NAMES), position=[0.0] * 8, velocity=[0.1] * 8,
                         effort=[0.0] * 8)
    message.header.stamp.sec, message.header.stamp.nanosec = divmod(stamp_ns, 10**9)
    return serialize_message(message)


@pytest.fixture
def plant(controller):
    """publish(stamp_ns) of the topic the controller is not woken by (or publish(bytes) of
    anything), once it is matched; and the commands the controller sent (their bytes)."""
    import rclpy
    from sensor_msgs.msg import JointState

    from sus.nodes.interface import WRITER_QOS

    (taken,) = controller.taken_topics
    node = rclpy.create_node('plant', namespace=controller.get_namespace())
    publisher = node.create_publisher(JointState, taken, WRITER_QOS)
    end = time.monotonic() + 20
    while publisher.get_subscription_count() < 1 and time.monotonic() < end:
        time.sleep(0.01)
    assert publisher.get_subscription_count() == 1
    commands = []
    send = controller.publisher.publisher.publish
    controller.publisher.publisher.publish = lambda data: (commands.append(data), send(data))

    def publish(stamp_ns_or_bytes):
        publisher.publish(stamp_ns_or_bytes if isinstance(stamp_ns_or_bytes, bytes)
                          else state(stamp_ns_or_bytes))

    yield publish, commands
    node.destroy_node()


def stamps(commands):
    from sus.cdr import header_stamp_ns

    return [header_stamp_ns(command) for command in commands]


def test_it_is_woken_by_the_last_of_its_topics_the_plant_publishes(controller):
    # Continuous skyhook reads the body's velocity and the deflection rate.
    assert set(controller.sources) == {STATE_TOPICS[0], STATE_TOPICS[1]}
    assert controller.woken_by == STATE_TOPICS[1]
    assert controller.taken_topics == [STATE_TOPICS[0]]


def test_a_state_is_answered_once_every_topic_brought_it(controller, plant):
    publish, commands = plant
    publish(1_000_000)
    time.sleep(0.3)   # in the controller's reader
    controller.on_state(state(1_000_000))
    assert stamps(commands) == [1_000_000]


@pytest.fixture
def catch_up_ns(monkeypatch):
    """A wait for a lagging topic long enough to time on a loaded machine (1 ms shipped)."""
    from sus.nodes import controller

    monkeypatch.setattr(controller, 'CATCH_UP_NS', 400_000_000)
    return controller.CATCH_UP_NS


def test_a_topic_that_comes_after_the_one_that_wakes_is_waited_for(controller, plant,
                                                                   catch_up_ns):
    publish, commands = plant
    later = threading.Timer(catch_up_ns / 4e9, publish, (2_000_000,))
    later.start()
    controller.on_state(state(2_000_000))
    later.join()
    assert stamps(commands) == [2_000_000]


def test_a_topic_that_never_brings_the_state_is_not_waited_for_long(controller, plant,
                                                                    catch_up_ns):
    publish, commands = plant
    publish(3_000_000)
    time.sleep(0.3)
    start = time.monotonic()
    controller.on_state(state(4_000_000))   # the other topic brought the one before only
    waited = time.monotonic() - start
    assert commands == []
    assert catch_up_ns / 1e9 <= waited < catch_up_ns / 1e9 + 0.5


def test_bytes_that_are_no_state_on_the_other_topic_are_not_waited_behind(controller, plant,
                                                                          catch_up_ns):
    """A stray publisher there would otherwise hold each state for the whole wait."""
    publish, commands = plant
    publish(b'not a state')
    time.sleep(0.3)
    start = time.monotonic()
    controller.on_state(state(5_000_000))
    assert commands == [] and time.monotonic() - start < catch_up_ns / 2e9


def test_state_0_is_answered_again_only_when_the_plant_still_asks(controller, plant):
    publish, commands = plant
    publish(0)
    time.sleep(0.3)

    def plant_asks():
        controller.on_state(state(0))

    retry_s = HANDSHAKE_RETRY_NS / 1e9
    plant_asks()
    assert stamps(commands) == [0]
    plant_asks()   # a repeat already on its way when the answer went out
    time.sleep(retry_s / 2)
    plant_asks()   # as the first state of the run is, once the plant got the answer
    assert len(commands) == 1
    time.sleep(retry_s)
    plant_asks()   # asked again: the plant did not get the answer
    assert commands == [commands[0]] * 2
    plant_asks()
    assert len(commands) == 2


def test_a_lifecycle_shutdown_ends_the_controller_process(start_node, recorder):
    """Finalized, a managed node is done: the process reports what it published on
    /diagnostics, as at any end, says why it ends, and exits 0."""
    from diagnostic_msgs.msg import DiagnosticArray
    from lifecycle_msgs.msg import Transition
    from lifecycle_msgs.srv import ChangeState, GetState

    from sus.topics import DIAGNOSTICS_TOPIC

    process = start_node('controller', DOMAIN_ID, '-r', '__node:=finalized', '-p',
                         'law:=passive', '-p', 'realtime_priority:=0')
    client = recorder(DOMAIN_ID, {DIAGNOSTICS_TOPIC: DiagnosticArray}, name='lifecycle_client')
    get_state = client.node.create_client(GetState, '/finalized/get_state')
    change_state = client.node.create_client(ChangeState, '/finalized/change_state')
    assert client.spin_until(lambda: get_state.service_is_ready()
                             and change_state.service_is_ready(), 30.0)
    # Asked until it answers: the service has matched this client's reply reader.
    answer = client.call(get_state, GetState.Request(), timeout=1.0, attempts=30)
    assert answer is not None and answer.current_state.label == 'active'
    answer = client.call(change_state,
                         ChangeState.Request(transition=Transition(label='shutdown')))
    assert answer is not None and answer.success
    # Asked at once, as `ros2 lifecycle get` after `set` is, it still answers.
    answer = client.call(get_state, GetState.Request(), timeout=0.5)
    assert answer is not None and answer.current_state.label == 'finalized'
    assert client.wait_for_all_published('finalized', [DIAGNOSTICS_TOPIC])
    assert process.wait(10.0) == 0
    output = process.output()
    assert output.count('finalized by a lifecycle shutdown: ending in 1 s') == 1, output
    assert 'published 1 messages on 2 topics: /damper/command 0, /diagnostics 1' in output
