"""A node stopped past the transport's lease is forgotten by the others; back, its writers
are named again (sus.nodes.announce). Before, the plant took the owner's commands from 'a
node not yet named' for the rest of the run: 23 095 of them after a controller stopped 8 s
20 s before the end of a real-time run. Fast DDS does not always discover it again at all:
then the node's own log says what to do."""

import signal

import pytest
from sensor_msgs.msg import JointState

from sus.topics import COMMAND_TOPIC

DOMAIN_ID = 196
LEASE_S = 5.0   # config/fastdds.xml


def writers(watcher):
    """The node names of the command topic's writers, as ``watcher``'s graph gives them."""
    return [info.node_name for info in watcher.node.get_publishers_info_by_topic(COMMAND_TOPIC)]


@pytest.mark.alone
def test_a_controller_stopped_past_the_lease_is_named_again_once_back(start_node, recorder):
    watcher = recorder(DOMAIN_ID, {COMMAND_TOPIC: JointState}, name='watcher')
    controller = start_node('controller', DOMAIN_ID, '-p', 'law:=passive')
    assert watcher.spin_until(lambda: writers(watcher) == ['controller'], 30.0), \
        controller.output()
    controller.process.send_signal(signal.SIGSTOP)
    try:
        # Forgotten once the lease has run out (counted from its last announcement).
        assert watcher.spin_until(lambda: writers(watcher) == [], LEASE_S + 5.0)
        watcher.spin_until(lambda: False, 1.0)
    finally:
        controller.process.send_signal(signal.SIGCONT)
    # Discovered again within a few announcements (0.5 s) where Fast DDS does, unnamed (its
    # entity list not sent again by itself), then named within a look of its steady timer
    # (1 s) and the list's way here.
    if watcher.spin_until(lambda: writers(watcher) != [], 5.0):
        assert watcher.spin_until(lambda: writers(watcher) == ['controller'], 5.0), \
            (writers(watcher), controller.output())
    # Either way, it says it was away.
    assert watcher.spin_until(lambda: 'made itself known again' in controller.output(), 5.0)
    assert controller.output().count('made itself known again') == 1, controller.output()
