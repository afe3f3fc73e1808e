"""The road follows the plant's /clock ticks, not its steps: on each tick it publishes what
the plant steps towards until the next tick, and lead_steps more (docs/topics.md)."""

import pytest

from sus.cdr import header_stamp_ns
from sus.config import ConfigError

DOMAIN_ID = 178
STEP_NS = 1_000_000
TICK_STEPS = 10   # config/vehicle.yaml: plant.clock_period_steps
LEAD_STEPS = 10   # config/nodes.yaml


class Sent:
    """Stands for the road's publisher: the steps of the samples it was given."""

    def __init__(self):
        self.steps = []

    def publish(self, data):
        self.steps.append(header_stamp_ns(data) // STEP_NS)

    def take(self):
        steps, self.steps = self.steps, []
        return steps


@pytest.fixture
def started():
    """``started(make, name, *parameters)``: the node ``make(argv)`` with ``parameters``."""
    import rclpy

    def start(make, name, *parameters):
        argv = [name, '--ros-args', '-p', 'realtime_priority:=0', *parameters]
        rclpy.init(args=argv, domain_id=DOMAIN_ID)
        return make(argv)

    yield start
    rclpy.try_shutdown()


def road(started, *parameters):
    from sus.nodes.road import RoadNode

    return started(RoadNode, 'road', *parameters)


def tick(k):
    from builtin_interfaces.msg import Time
    from rclpy.serialization import serialize_message
    from rosgraph_msgs.msg import Clock

    sec, nanosec = divmod(k * STEP_NS, 10**9)
    return serialize_message(Clock(clock=Time(sec=sec, nanosec=nanosec)))


def test_each_tick_brings_the_samples_up_to_the_next_tick_and_the_lead(started):
    node = road(started)
    node.publisher = sent = Sent()
    ahead = TICK_STEPS + LEAD_STEPS
    node.on_clock(tick(0))
    assert sent.take() == list(range(ahead + 1))
    node.on_clock(tick(TICK_STEPS))
    assert sent.take() == list(range(ahead + 1, TICK_STEPS + ahead + 1))
    # A repeated tick: the plant waits to start, and has it all again.
    node.on_clock(tick(TICK_STEPS))
    assert sent.take() == list(range(TICK_STEPS, TICK_STEPS + ahead + 1))
    # Time going back: a new run.
    node.on_clock(tick(0))
    assert sent.take() == list(range(ahead + 1))
    # A tick between steps is no plant's.
    node.on_clock(tick(0)[:-4] + (500_000).to_bytes(4, 'little'))
    assert sent.take() == []
    node.destroy_node()


def test_a_plant_ticking_less_often_is_followed(started):
    # A plant given another params file: ticks every 20 steps, where the road's say 10.
    node = road(started)
    node.publisher = sent = Sent()
    node.on_clock(tick(0))
    sent.take()
    node.on_clock(tick(20))
    assert sent.take() == list(range(TICK_STEPS + LEAD_STEPS + 1, 20 + 20 + LEAD_STEPS + 1))
    assert not node.told_period   # one tick may have been lost on the way
    node.on_clock(tick(40))
    node.on_clock(tick(60))
    assert sent.take() == list(range(20 + 20 + LEAD_STEPS + 1, 60 + 20 + LEAD_STEPS + 1))
    assert node.told_period
    node.destroy_node()


def test_a_tick_lost_on_the_way_is_no_other_period(started):
    node = road(started)
    node.publisher = Sent()
    for k in (0, 10, 30, 40, 60, 70, 80):   # ticks 20 and 50 lost
        node.on_clock(tick(k))
    assert not node.told_period
    node.destroy_node()


def test_ticks_taken_late_are_no_other_period(started):
    # Starved of CPU, the road said "/clock ticks every 50 steps, ... give the road the
    # plant's parameters".
    node = road(started)
    node.publisher = Sent()
    for k in (0, 50, 80, 120, 130, 170):
        node.on_clock(tick(k))
    assert not node.told_period
    node.destroy_node()


def test_a_lead_the_plant_cannot_hold_is_refused(started):
    import rclpy

    with pytest.raises(ConfigError, match='lead_steps: with plant.clock_period_steps 10 it '
                                          'must be below 90, got 90'):
        road(started, '-p', 'lead_steps:=90')
    rclpy.try_shutdown()
    # Of a run (a run id): the refused road's participant, in this process, could still be
    # on the graph, which a road started by hand takes for another run's.
    road(started, '-p', 'lead_steps:=89', '-p', 'run_id:=test').destroy_node()


@pytest.mark.parametrize('node', ['road', 'plant'])
def test_a_clock_period_out_of_range_is_refused(started, node):
    from sus.nodes.plant import PlantNode

    make = {'road': lambda *parameters: road(started, *parameters),
            'plant': lambda *parameters: started(PlantNode, 'plant', *parameters)}
    with pytest.raises(ConfigError, match=r'\(command line\): plant.clock_period_steps: .*out '
                                          r'of range. Min: 1, Max: 50, value: 0'):
        make[node]('-p', 'plant.clock_period_steps:=0')
