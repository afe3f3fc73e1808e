"""The road node: the road height under each of the 8 wheels, ahead of the plant's clock.

On each /clock tick t_k it publishes the sample for t_{k + lead_steps}, stamped with that
time, so the plant always holds the sample it steps towards. A repeated tick (the plant
waiting to start) or one going back (a new run) makes it re-send from t_k.
"""

import sys

from rclpy.node import Node
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState

from sus.cdr import joint_state_frame
from sus.nodes.interface import ANY_MODE_WRITER_QOS, CLOCK_QOS, Publications, subscribed
from sus.nodes.main import run_node
from sus.nodes.pacing import Spinner
from sus.nodes.parameters import NodeParameters
from sus.nodes.realtime import freeze_heap, tune_process
from sus.topics import CLOCK_TOPIC, CORNER_NAMES, NS_PER_S, ROAD_TOPIC, stamp_to_ns, step_ns
from sus_road import make_road


class RoadNode(Node):
    """Publishes road samples of the profile chosen by ``profile``."""

    def __init__(self, argv=None):
        super().__init__('road')
        params = NodeParameters(self, argv)
        own = params.declare_own('road')
        self.profile = own.profile
        self.lead = own.lead_steps
        self.wait_for_node = own.wait_for_node
        self.priority = own.realtime_priority
        self.axles = params.declare_section('vehicle', ['axle_positions_m'])['axle_positions_m']
        rate_hz = params.declare_section('plant', ['rate_hz'])['rate_hz']
        params.declare_section(self.profile)
        self.step_ns = params.build('plant', lambda rate_hz: step_ns(rate_hz),
                                    values={'rate_hz': rate_hz})
        self.step_s = self.step_ns / NS_PER_S

        def build(values):
            return params.build(self.profile, make_road, self.profile, self.axles, values=values)

        self.road = build(params.section(self.profile))
        params.watch(self.profile, build, self._use_road)

        self.sample = joint_state_frame(CORNER_NAMES, fields=('position',))
        self.heights = self.sample.views['position']
        self.published = -1   # last step sent
        self.last_tick = -1
        self.publications = Publications(self)
        self.publisher = self.publications.track(
            self.create_publisher(JointState, ROAD_TOPIC, ANY_MODE_WRITER_QOS))
        self.create_subscription(Clock, CLOCK_TOPIC, self.on_clock, CLOCK_QOS)

    def _use_road(self, road):
        self.road = road
        self.get_logger().info(f'{self.profile} parameters changed')

    def on_clock(self, message):
        k, offset = divmod(stamp_to_ns(message.clock), self.step_ns)
        if offset:
            return
        if self.wait_for_node:
            # The plant repeats its first tick until answered: nothing is lost by waiting.
            if not subscribed(self, self.publisher, self.wait_for_node):
                return
            self.wait_for_node = ''
        if k <= self.last_tick:
            self.published = k - 1
        self.last_tick = k
        for j in range(max(self.published + 1, k), k + self.lead + 1):
            self.heights[:] = self.road.heights(j * self.step_s)
            self.sample.set_stamp(j * self.step_ns)
            self.publisher.publish(self.sample.data())
            self.published = j


def run(node, executor):
    # A sample is due lead_steps after the tick asking for it: at ordinary priority beside
    # the real-time plant and controller the road starved, the plant stepping on stale ones.
    tune_process(node.priority)
    freeze_heap()
    Spinner(executor).serve()


def main(args=None):
    return run_node('road', RoadNode, run, args)


if __name__ == '__main__':
    sys.exit(main())
