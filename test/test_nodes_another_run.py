"""A node started by hand onto a ROS domain that another run is on refuses to start, in one
line naming the domain and what it saw (sus.nodes.graph.refuse_another_run). Every node here
is started by hand: no run id."""

import re
import time

from sus.nodes.graph import DISCOVERY_NS
from sus.topics import COMMAND_TOPIC, ROAD_TOPIC, SUSPENSION_TOPIC

ADVICE = (r': give this node a ROS_DOMAIN_ID of its own, or a namespace '
          r'\(--ros-args -r __ns:=/<name>\)$')
REFUSAL_S = 20.0   # a node's start-up, then DISCOVERY_NS of looking


def refusal(node, domain_id, what):
    return re.compile(rf'^{node}: error: another run is on ROS domain {domain_id} \({what}\)'
                      + ADVICE, re.MULTILINE)


def test_a_second_plant_refuses_to_start(start_node, recorder):
    start_node('plant', 153, '-p', 'realtime_priority:=0')   # waits for its road
    recorder(153, {}).wait_for_publishers([SUSPENSION_TOPIC])
    second = start_node('plant', 153, '-p', 'realtime_priority:=0', run_id=None)
    assert second.wait(REFUSAL_S) == 2, second.output()
    assert refusal('plant', 153, 'suspension/state is published by /plant, /plant').search(
        second.output()), second.output()
    assert 'waiting for the road' not in second.output()   # it did not start


def test_a_second_road_refuses_to_start(start_node, recorder):
    start_node('road', 154, '-p', 'realtime_priority:=0')
    recorder(154, {}).wait_for_publishers([ROAD_TOPIC])
    second = start_node('road', 154, '-p', 'realtime_priority:=0', run_id=None)
    assert second.wait(REFUSAL_S) == 2, second.output()
    assert refusal('road', 154, 'road/heights is published by /road, /road').search(
        second.output()), second.output()


def test_a_controller_under_a_running_ones_name_refuses_and_the_next_of_a_swap_starts(
        start_node, recorder):
    start_node('plant', 156, '-p', 'realtime_priority:=0')
    start_node('controller', 156, '-p', 'realtime_priority:=0', '-p', 'law:=passive')
    recorder(156, {}).wait_for_publishers([SUSPENSION_TOPIC, COMMAND_TOPIC])
    same_name = start_node('controller', 156, '-p', 'realtime_priority:=0', '-p',
                           'law:=passive', run_id=None)
    assert same_name.wait(REFUSAL_S) == 2, same_name.output()
    assert refusal('controller', 156, 'damper/command is published by 2 nodes named '
                   '/controller').search(same_name.output()), same_name.output()
    # Once that one has gone (while both were there, the domain held two runs' controllers).
    next_one = start_node('controller', 156, '-r', '__node:=skyhook', '-p',
                          'realtime_priority:=0', '-p', 'law:=continuous_skyhook', '-p',
                          'initial_state:=inactive', run_id=None)
    end = time.monotonic() + REFUSAL_S
    while 'configured' not in next_one.output() and time.monotonic() < end:
        time.sleep(0.1)
    time.sleep(1.5 * DISCOVERY_NS / 1e9)   # past its look at the graph, which follows
    assert next_one.process.poll() is None, next_one.output()
    assert 'error' not in next_one.output(), next_one.output()
