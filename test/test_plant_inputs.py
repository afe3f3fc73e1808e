"""What the real-time plant takes once a step, its state out (PlantNode.take_inputs): a
command answering that very state waits for the next step, the one-step delay of real
time, however soon it came."""

import time

import pytest
from sensor_msgs.msg import JointState

from sus.topics import COMMAND_TOPIC, CORNER_NAMES, ROAD_TOPIC, set_stamp

DOMAIN_ID = 209
STEP_NS = 1_000_000


@pytest.fixture
def plant():
    import rclpy

    from sus.nodes.plant import PlantNode

    argv = ['plant', '--ros-args', '-p', 'realtime_priority:=0', '-p', 'mode:=realtime']
    rclpy.init(args=argv, domain_id=DOMAIN_ID)
    node = PlantNode(argv)
    yield node
    node.destroy_node()
    rclpy.try_shutdown()


def command(step, current, controller='/controller'):
    message = JointState(name=list(CORNER_NAMES), position=[current] * len(CORNER_NAMES))
    message.header.frame_id = controller
    set_stamp(message.header.stamp, step * STEP_NS)
    return message


def matched_publisher(plant, node=None, topic=COMMAND_TOPIC):
    """A publisher on ``topic`` of ``node`` (default: the plant itself) the plant has
    matched."""
    publisher = (node or plant).create_publisher(JointState, topic, 10)
    deadline = time.monotonic() + 10.0
    while plant.count_publishers(topic) == 0 or publisher.get_subscription_count() == 0:
        assert time.monotonic() < deadline
        time.sleep(0.05)
    time.sleep(0.5)   # matched on both sides: best effort drops what comes before
    return publisher


def test_a_command_answering_the_state_just_sent_is_applied_from_the_next_step(plant):
    publisher = matched_publisher(plant)
    arbiter = plant.arbiter
    plant.publish_state(4)
    plant.state_sent()
    plant.publish_state(5)   # as the real-time pacer does: state 5 out, then the taking
    publisher.publish(command(4, 0.4))   # the answer to state 4
    publisher.publish(command(5, 0.5))   # to state 5, already in when the plant takes
    time.sleep(0.5)
    plant.take_inputs()
    # Taken as having come before state 5: the freshest answer, not one a step late.
    assert arbiter.state_step == 4 and arbiter.command_step == 4
    assert arbiter.current[0] == 0.4 and arbiter.counts.late == 0
    assert len(plant.held) == 1
    plant.state_sent()
    plant.publish_state(6)
    plant.take_inputs()
    assert arbiter.command_step == 5 and arbiter.current[0] == 0.5
    assert plant.held == [] and arbiter.counts.received == 2


def test_a_new_owner_answering_in_time_is_followed_from_the_next_step(plant):
    """Make before break costs no step: a swap waited for the outgoing controller to fall
    behind (seconds) while the plant took the new owner's answers as a step late."""
    import rclpy

    # Each controller a node of its own: the plant takes a command under a name only from
    # that node's writers.
    nodes = {name: rclpy.create_node(name[1:]) for name in ('/a', '/b')}
    publishers = {name: matched_publisher(plant, node) for name, node in nodes.items()}
    arbiter = plant.arbiter

    def step(k, *answers):
        """As the real-time pacer: state k out, the answers that came meanwhile taken."""
        plant.publish_state(k)
        for controller in answers:
            publishers[controller].publish(
                command(k - 1, 0.5 if controller == '/a' else 1.5, controller))
        time.sleep(0.5)   # delivered (best effort, matched: nothing lost on this host)
        plant.take_inputs()
        plant.state_sent()
        return arbiter.select(k)[1]

    plant.publish_state(0)
    plant.state_sent()
    assert step(1, '/a') == '/a'   # the first to command owns the dampers
    arbiter.hand_over('/b')
    assert step(2, '/a', '/b') == '/b'
    assert arbiter.counts.late == 0
    assert [event.kind for event in arbiter.drain_events()][-2:] == ['handover', 'swap']
    for node in nodes.values():
        node.destroy_node()


def test_the_road_is_the_writer_of_the_first_sample_and_another_is_never_stepped_on(plant):
    """A stray best-effort writer on road/heights drove the plant for up to 1.3 s, until
    the graph showed it, and the bag (whose reader never matched it) held only the road."""
    import rclpy

    nodes = {name: rclpy.create_node(name) for name in ('road', 'stray')}
    publishers = {name: matched_publisher(plant, node, ROAD_TOPIC)
                  for name, node in nodes.items()}

    def sample(step, height):
        message = JointState(name=list(CORNER_NAMES), position=[height] * len(CORNER_NAMES))
        set_stamp(message.header.stamp, step * STEP_NS)
        return message

    publishers['road'].publish(sample(1, 0.01))
    time.sleep(0.5)
    plant.take_inputs()
    publishers['stray'].publish(sample(2, 0.3))   # ahead of the road's
    publishers['road'].publish(sample(3, 0.03))
    time.sleep(0.5)
    plant.take_inputs()
    road = plant.road
    assert road.has(1) and not road.has(2) and road.has(3)
    assert road.advance(3) and list(road.now) == [0.03] * len(CORNER_NAMES)
    assert plant.report.counters.road_foreign == 1
    assert plant.report.counters.road_rejected == 0
    for node in nodes.values():
        node.destroy_node()


def test_the_steps_in_fail_safe_while_the_plant_is_behind_are_counted_apart(plant):
    """A plant stopped for 2 s caught up faster than its controller could answer: the
    watchdog's steps were said to be the controller's."""
    publisher = matched_publisher(plant)
    plant.publish_state(0)
    plant.state_sent()
    publisher.publish(command(0, 0.5))
    time.sleep(0.5)
    counters, arbiter = plant.report.counters, plant.arbiter
    for k in range(1, 40):   # as the real-time pacer; no more commands: the watchdog trips
        counters.state_out(2 * STEP_NS if k >= 30 else 0, STEP_NS)   # behind from step 30
        plant.publish_state(k)
        plant.take_inputs()
        plant.state_sent()
        plant.step(k)
    assert arbiter.fail_safe_since is not None and arbiter.counts.fail_safe_steps > 10
    assert counters.fail_safe_behind == 10 and counters.missed_steps == 10
