"""Stand-in for the plant node: publishes the plant and command topics at a fixed rate.

Each message is the sus.bag.topics JointState of a constant sample with the header stamp
of its step; ``--count`` steps, then it prints how many it published and exits. Used by
benchmarks/recording.py while the real plant node is not there.
"""

import argparse
import sys
import time

import numpy as np


def messages(store, step, names_by_topic):
    """Serialized JointState per topic for plant step ``step`` at 1 kHz."""
    joint_state = store.types['sensor_msgs/msg/JointState']
    header = store.types['std_msgs/msg/Header']
    stamp = store.types['builtin_interfaces/msg/Time']
    sec, nanosec = divmod(step * 1_000_000, 1_000_000_000)
    out = {}
    for topic, names in names_by_topic.items():
        values = np.full(len(names), float(step))
        message = joint_state(header(stamp(sec, nanosec), ''), list(names), values, values,
                              values)
        out[topic] = bytes(store.serialize_cdr(message, 'sensor_msgs/msg/JointState'))
    return out


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--rate', type=float, default=1000.0, help='steps per second [Hz]')
    parser.add_argument('--count', type=int, default=10_000, help='steps to publish')
    parser.add_argument('--wait', type=float, default=3.0,
                        help='seconds to wait for subscribers first')
    args = parser.parse_args()

    import rclpy
    from rclpy.qos import QoSProfile
    from rosbags.typesys import Stores, get_typestore
    from sensor_msgs.msg import JointState

    from sus.bag.topics import ALL_TOPICS
    from sus_plant import CORNERS

    rclpy.init()
    node = rclpy.create_node('fake_plant')
    publishers = {t: node.create_publisher(JointState, t, QoSProfile(depth=1000))
                  for t in ALL_TOPICS}
    store = get_typestore(Stores.ROS2_JAZZY)
    names = dict.fromkeys(ALL_TOPICS, CORNERS)
    deadline = time.monotonic() + args.wait
    while time.monotonic() < deadline and not all(
            p.get_subscription_count() for p in publishers.values()):
        time.sleep(0.05)
    period_ns = int(1e9 / args.rate)
    start = time.perf_counter_ns()
    for step in range(args.count):
        for topic, data in messages(store, step, names).items():
            publishers[topic].publish(data)
        delay = start + (step + 1) * period_ns - time.perf_counter_ns()
        if delay > 0:
            time.sleep(delay * 1e-9)
    elapsed = (time.perf_counter_ns() - start) * 1e-9
    print(f'published {args.count * len(publishers)} messages in {elapsed:.2f} s', flush=True)
    time.sleep(1.0)  # let the last messages reach the recorder before the publishers go
    node.destroy_node()
    rclpy.try_shutdown()
    return 0


if __name__ == '__main__':
    sys.exit(main())
