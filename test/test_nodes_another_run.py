"""A node started by hand onto a ROS domain that another run is on refuses to start, in one
line naming the domain and what it saw, and before it has made a writer the run there would
see (sus.nodes.graph.refuse_another_run). The newcomers here are started by hand (no run
id); the runs already there are tests' runs."""

import re
import time

from sus.topics import ROAD_TOPIC, SUSPENSION_TOPIC

REFUSAL_S = 20.0   # a node's start-up, then DISCOVERY_NS of looking


def refused(node, domain_id, what):
    """A pattern of the refusal line of ``node``, the graph showing ``what`` (a regex)."""
    return re.compile(rf'^{node}: error: another run is on ROS domain {domain_id} \({what}\): '
                      rf'give this node a ROS_DOMAIN_ID of its own, or a namespace '
                      rf'\(--ros-args -r __ns:=/<name>\)$', re.MULTILINE)


def wait_for_line(process, text):
    end = time.monotonic() + REFUSAL_S
    while text not in process.output():
        assert time.monotonic() < end and process.process.poll() is None, process.output()
        time.sleep(0.1)


def test_a_second_plant_refuses_unseen_by_the_run_there(start_node):
    start_node('road', 153, '-p', 'realtime_priority:=0')
    start_node('controller', 153, '-p', 'realtime_priority:=0', '-p', 'law:=passive')
    plant = start_node('plant', 153, '-p', 'realtime_priority:=0')
    wait_for_line(plant, 'running in realtime mode')
    second = start_node('plant', 153, '-p', 'realtime_priority:=0', run_id=None)
    # Its states remapped away, it would still tick the road and follow the controller.
    remapped = start_node('plant', 153, '-p', 'realtime_priority:=0', '-r',
                          f'{SUSPENSION_TOPIC}:=other/state', run_id=None)
    assert second.wait(REFUSAL_S) == 2, second.output()
    assert refused('plant', 153, f'{SUSPENSION_TOPIC} is published by /plant; .*another '
                   f'node is named /plant').search(second.output()), second.output()
    assert 'waiting for the road' not in second.output()   # it did not start
    assert remapped.wait(REFUSAL_S) == 2, remapped.output()
    assert refused('plant', 153, '/clock is published by /plant; another node is named '
                   '/plant').search(remapped.output()), remapped.output()
    time.sleep(2.0)   # two of the running plant's looks at the graph, once a second
    assert 'another run' not in plant.output(), plant.output()


def test_a_second_road_refuses_to_start(start_node, recorder):
    start_node('road', 154, '-p', 'realtime_priority:=0')
    recorder(154, {}).wait_for_publishers([ROAD_TOPIC])
    second = start_node('road', 154, '-p', 'realtime_priority:=0', run_id=None)
    assert second.wait(REFUSAL_S) == 2, second.output()
    # The running road may be seen before its name is.
    assert refused('road', 154, f'{ROAD_TOPIC} is published by (/road; another node is named '
                   '/road|a node not yet named)').search(second.output()), second.output()


def test_a_controller_named_as_a_running_one_refuses_and_the_next_of_a_swap_starts(
        start_node):
    start_node('plant', 156, '-p', 'realtime_priority:=0')
    running = start_node('controller', 156, '-p', 'realtime_priority:=0', '-p',
                         'law:=passive')
    wait_for_line(running, 'active: commanding')
    # Unconfigured, it has no command writer yet: its name gives it away.
    namesake = start_node('controller', 156, '-p', 'realtime_priority:=0', '-p',
                          'law:=passive', '-p', 'initial_state:=unconfigured', run_id=None)
    next_one = start_node('controller', 156, '-r', '__node:=skyhook', '-p',
                          'realtime_priority:=0', '-p', 'law:=continuous_skyhook', '-p',
                          'initial_state:=inactive', run_id=None)
    assert namesake.wait(REFUSAL_S) == 2, namesake.output()
    assert refused('controller', 156, 'another node is named /controller').search(
        namesake.output()), namesake.output()
    wait_for_line(next_one, 'configured: continuous_skyhook')   # after its look
    assert 'error' not in next_one.output(), next_one.output()
