"""The road node: the road height under each of the 8 wheels, ahead of the plant's clock.

On each /clock tick t_k it publishes every sample up to t_{k + c + lead_steps}, each stamped
with its time, c being the steps between ticks: the plant holds the samples it steps towards
until the next tick, and lead_steps more while that tick is on its way. A repeated tick (the
plant waiting to start) or one going back (a new run) makes it re-send from t_k.
"""

if __name__ == '__main__':
    # Before the imports below: a Ctrl-C during them ends the node quietly.
    from sus.nodes.entry import road

    road()

import time

import numpy as np
from rclpy.node import Node
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState

from sus.cdr import header_stamp_ns, joint_state_frame
from sus.config import ConfigError
from sus.nodes.graph import refuse_another_run
from sus.nodes.interface import (
    ANY_MODE_WRITER_QOS,
    CLOCK_READER_QOS,
    ROAD_READER_QOS,
    Publications,
    subscribed,
)
from sus.nodes.main import run_node
from sus.nodes.pacing import Spinner
from sus.nodes.parameters import NodeParameters
from sus.nodes.realtime import freeze_heap, tune_process
from sus.topics import CLOCK_TOPIC, CORNER_NAMES, NS_PER_S, ROAD_TOPIC
from sus_plant.plant import step_ns
from sus_road import make_road
from sus_road.change import RoadChange, settled

# Road samples computed at once: a profile's heights cost 5-28 us a call, nearly all of it
# numpy's overhead, whether for one time or a hundred.
CHUNK_STEPS = 100
# A change of the road's parameters at run time blends in over this long [s]: set at once,
# a sine's amplitude from 0.5 to -0.5 m stepped the road 0.95 m in one sample.
ROAD_CHANGE_S = 1.0
# A Clock's CDR bytes: the encapsulation, then its stamp.
CLOCK_BYTES = 12
TOLD_AFTER_TICKS = 3


class RoadNode(Node):
    """Publishes road samples of the profile chosen by ``profile``."""

    def __init__(self, argv=None):
        super().__init__('road')
        created_ns = time.monotonic_ns()   # when it joined the graph
        params = NodeParameters(self, argv)
        own = params.declare_own('road')
        self.profile = own.profile
        self.wait_for_node = own.wait_for_node
        self.priority = own.realtime_priority
        self.axles = params.declare_section('vehicle', ['axle_positions_m'])['axle_positions_m']
        stepping = params.declare_section('plant', ['rate_hz', 'clock_period_steps'])
        params.declare_section(self.profile)
        self.step_ns = params.build('plant', lambda rate_hz, clock_period_steps: step_ns(rate_hz),
                                    values=stepping)
        self.step_s = self.step_ns / NS_PER_S
        self.clock_period_steps, self.lead = stepping['clock_period_steps'], own.lead_steps
        # A tick's samples must all fit in the plant's reader.
        self.longest_period = ROAD_READER_QOS.depth - 1 - self.lead
        if self.clock_period_steps > self.longest_period:
            raise ConfigError(
                f'{params.source("lead_steps")}: lead_steps: with plant.clock_period_steps '
                f'{self.clock_period_steps} it must be below '
                f'{ROAD_READER_QOS.depth - self.clock_period_steps}, got {self.lead}')
        self.longer_ticks = 0   # ticks in a row that came longer_apart steps apart, past
        self.longer_apart = 0   # the period
        self.told_period = False

        def build(values):
            return params.build(self.profile, make_road, self.profile, self.axles, values=values)

        self.road = build(params.section(self.profile))
        params.watch(self.profile, build, self._use_road)

        self.sample = joint_state_frame(CORNER_NAMES, fields=('position',))
        self.heights = self.sample.views['position']
        self.chunk_start = 0    # the step of the first row of chunk
        self.chunk = np.empty((0, len(CORNER_NAMES)))   # heights of the coming steps
        self.published = -1   # last step sent
        self.last_tick = -1
        # The first samples now: a road may draw itself, and its lookup be compiled, on its
        # first use, which would otherwise fall on the first tick.
        self._heights(0)
        if not own.run_id:   # started by hand
            refuse_another_run(self, 'road', created_ns)
        self.publications = Publications(self)
        self.publisher = self.publications.track(
            self.create_publisher(JointState, ROAD_TOPIC, ANY_MODE_WRITER_QOS))
        # Taken as bytes: the stamp is all a tick says.
        self.create_subscription(Clock, CLOCK_TOPIC, self.on_clock, CLOCK_READER_QOS, raw=True)

    def _use_road(self, road):
        # The new parameters blended in from the next sample on, drawn here rather than on
        # a tick.
        start_s = (self.published + 1) * self.step_s
        self.road = RoadChange(settled(self.road, start_s), road, start_s, ROAD_CHANGE_S)
        self.chunk = self.chunk[:0]
        self._heights(self.published + 1)
        self.get_logger().info(f'{self.profile} parameters changed: blended in over '
                               f'{ROAD_CHANGE_S:g} s')

    def _heights(self, j):
        """The heights at step ``j``, from the chunk computed for it."""
        row = j - self.chunk_start
        if not 0 <= row < len(self.chunk):
            self.chunk_start, row = j, 0
            times = np.arange(j, j + CHUNK_STEPS) * self.step_s
            self.road = settled(self.road, times[0])
            self.chunk = self.road.heights(times)
        return self.chunk[row]

    def on_clock(self, data):
        if len(data) < CLOCK_BYTES:
            return   # not a Clock (a stray publisher of bytes)
        k, offset = divmod(header_stamp_ns(data), self.step_ns)
        if offset:
            return
        if self.wait_for_node:
            # The plant repeats its first tick until answered: nothing is lost by waiting.
            if not subscribed(self, self.publisher, self.wait_for_node):
                return
            self.wait_for_node = ''
        if k <= self.last_tick:
            self.published = k - 1
        period, apart = self.clock_period_steps, k - self.last_tick
        if self.last_tick >= 0 and period < apart <= self.longest_period:
            # A plant with a longer period than this node's (another params file) is
            # followed, so that its steps still find their samples; said once it is seen
            # on TOLD_AFTER_TICKS ticks in a row, the same, not for a tick lost on the way
            # (best effort), the plant's asking again, or ticks taken late (starved of CPU:
            # 50, then 30 steps apart).
            self.longer_ticks = self.longer_ticks + 1 if apart == self.longer_apart else 1
            self.longer_apart = period = apart
            if self.longer_ticks >= TOLD_AFTER_TICKS and not self.told_period:
                self.told_period = True
                # A plant catching up on missed steps ticks faster than this node takes
                # ticks: every 5th was seen 50 steps apart, with the same parameters.
                self.get_logger().warning(
                    f'/clock ticks came {period} steps apart {TOLD_AFTER_TICKS} times in a '
                    f'row, plant.clock_period_steps here is {self.clock_period_steps}: a '
                    f'plant of other parameters (give the road the plant\'s), or ticks lost '
                    f'while this node fell behind')
        else:
            self.longer_ticks = 0
        self.last_tick = k
        for j in range(max(self.published + 1, k), k + period + self.lead + 1):
            self.heights[:] = self._heights(j)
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
