"""What the real-time plant takes once a step, its state out (PlantNode.take_inputs): a
command answering that very state waits for the next step, the one-step delay of real
time, however soon it came."""

import time

import pytest
from sensor_msgs.msg import JointState

from sus.topics import COMMAND_TOPIC, CORNER_NAMES, set_stamp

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


def command(step, current):
    message = JointState(name=list(CORNER_NAMES), position=[current] * len(CORNER_NAMES))
    message.header.frame_id = '/controller'
    set_stamp(message.header.stamp, step * STEP_NS)
    return message


def test_a_command_answering_the_state_just_sent_is_applied_from_the_next_step(plant):
    publisher = plant.create_publisher(JointState, COMMAND_TOPIC, 10)
    deadline = time.monotonic() + 10.0
    while plant.count_publishers(COMMAND_TOPIC) == 0 or publisher.get_subscription_count() == 0:
        assert time.monotonic() < deadline
        time.sleep(0.05)
    time.sleep(0.5)   # matched on both sides: best effort drops what comes before
    arbiter = plant.arbiter
    arbiter.state_sent(5, time.time_ns())
    publisher.publish(command(4, 0.4))   # the answer to state 4, a little late
    publisher.publish(command(5, 0.5))   # to state 5, already in when the plant takes
    time.sleep(0.5)
    plant.take_inputs()
    assert arbiter.command_step == 4 and arbiter.current[0] == 0.4
    assert len(plant.held) == 1
    arbiter.state_sent(6, time.time_ns())
    plant.take_inputs()
    assert arbiter.command_step == 5 and arbiter.current[0] == 0.5
    assert plant.held == [] and arbiter.counts.received == 2
