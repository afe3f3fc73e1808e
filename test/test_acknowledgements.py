"""A node's end: it waits for its reliable readers' acknowledgements, and says who it waits
for when that takes long (sus.nodes.interface.Publications.close)."""

import signal
import subprocess
import sys
import textwrap

from node_processes import ros_environment

DOMAIN_ID = 108

# A reader of /held that says when it has matched, then is stopped by the test.
READER = textwrap.dedent("""
    import rclpy
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from std_msgs.msg import String

    rclpy.init()
    node = rclpy.create_node('held_reader')
    node.create_subscription(String, 'held', lambda message: None,
                             QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE))
    print('subscribed', flush=True)
    rclpy.spin(node)
""")

# A node that publishes to it, then closes its publications, naming who it waits for after
# 0.5 s (5 s in the nodes) of its 20 s patience.
WRITER = textwrap.dedent("""
    import time

    import rclpy
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from std_msgs.msg import String

    from sus.nodes import interface

    interface.NAME_WAITED_FOR_NS = 500_000_000
    rclpy.init()
    node = rclpy.create_node('holder')
    publications = interface.Publications(node, patience_s=20.0)
    publisher = publications.track(node.create_publisher(
        String, 'held', QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)))
    # Matched by the writer itself, not only seen in the graph: unmatched, there is no one to
    # wait for (it closed at once, twice in a loaded suite).
    while publisher.get_subscription_count() == 0 or not any(
            info.node_name == 'held_reader'
            for info in node.get_subscriptions_info_by_topic('held')):
        time.sleep(0.05)
    print('matched', flush=True)
    input()   # the reader is stopped
    for _ in range(200):
        publisher.publish(String(data='x' * 1000))
    started = time.monotonic()
    publications.close()
    print(f'closed after {time.monotonic() - started:.1f} s', flush=True)
""")


def test_a_node_waiting_for_a_reader_at_its_end_names_it_and_ends_with_its_lease():
    env = ros_environment(DOMAIN_ID)
    reader = subprocess.Popen([sys.executable, '-c', READER], env=env, text=True,
                              stdout=subprocess.PIPE)
    writer = subprocess.Popen([sys.executable, '-c', WRITER], env=env, text=True,
                              stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                              stderr=subprocess.STDOUT)
    try:
        assert reader.stdout.readline() == 'subscribed\n'
        assert writer.stdout.readline() == 'matched\n'
        reader.send_signal(signal.SIGSTOP)
        writer.stdin.write('\n')
        writer.stdin.flush()
        output, _ = writer.communicate(timeout=40.0)
    finally:
        for process in (writer, reader):
            process.kill()
            process.wait()
    assert 'waiting up to 19.5 s more for the reliable readers to acknowledge: ' \
           '/held (/held_reader)' in output, output
    # The stopped reader's lease (5 s, config/fastdds.xml) ends the wait, not the patience.
    closed_after = float(output.split('closed after ')[1].split()[0])
    assert closed_after < 15.0, output
