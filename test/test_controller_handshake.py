"""The handshake from the controller's side: state 0, repeated while the plant waits for its
answer, is answered once, and again only when the plant still asks twice long after the
answer went out (it never got it), with the same command."""

import time

import pytest

from sus.topics import CORNER_NAMES, HANDSHAKE_RETRY_NS

DOMAIN_ID = 219


@pytest.fixture
def controller():
    import rclpy

    from sus.nodes.controller import ControllerNode

    argv = ['controller', '--ros-args', '-p', 'realtime_priority:=0']
    rclpy.init(args=argv, domain_id=DOMAIN_ID)
    node = ControllerNode(argv)
    node.start()
    yield node
    node.destroy_node()
    rclpy.try_shutdown()


def state_0(node):
    """{topic: bytes} of state 0 on each topic the law reads."""
    from rclpy.serialization import serialize_message
    from sensor_msgs.msg import JointState

    zeros = [0.0] * len(CORNER_NAMES)
    message = JointState(name=list(CORNER_NAMES), position=zeros, velocity=zeros, effort=zeros)
    return {topic: serialize_message(message) for topic in node.sources}


def test_state_0_is_answered_again_only_when_the_plant_still_asks(controller):
    sent = []
    publish = controller.publisher.publisher.publish
    controller.publisher.publisher.publish = lambda data: (sent.append(bytes(data)),
                                                           publish(data))

    state = state_0(controller)
    # The topics the controller is not woken by it takes from their readers.
    controller.readers.newest = lambda subscription: state[subscription.topic_name.lstrip('/')]

    def plant_asks():
        controller.on_state(state[controller.woken_by])

    retry_s = HANDSHAKE_RETRY_NS / 1e9
    plant_asks()
    assert len(sent) == 1
    plant_asks()   # a repeat already on its way when the answer went out
    time.sleep(retry_s / 2)
    plant_asks()   # as the first state of the run is, once the plant got the answer
    assert len(sent) == 1
    time.sleep(retry_s)
    plant_asks()   # asked again: the plant did not get the answer
    assert sent == [sent[0]] * 2
    plant_asks()
    assert len(sent) == 2
