"""``sus up``: starts the three nodes, ends with the run or on Ctrl-C, reports failures."""

import os
import re
import signal
import subprocess
import sys
import time

import pytest
from node_processes import Recorder, node_processes, ros_environment
from sensor_msgs.msg import JointState

from sus.cli.up import DISCOVERY_S
from sus.topics import SUSPENSION_TOPIC


def sus_up(domain_id, *args):
    return subprocess.Popen([sys.executable, '-m', 'sus.cli.main', 'up',
                             '--domain-id', str(domain_id), *args],
                            env=ros_environment(0), stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True, start_new_session=True)


@pytest.fixture
def run():
    started = []

    def start(*args):
        started.append(sus_up(*args))
        return started[-1]

    yield start
    for process in started:
        if process.poll() is None:
            process.kill()
        process.communicate()


def test_lockstep_run_ends_by_itself(run):
    process = run(138, '--mode', 'lockstep', '--controller', 'passive', '--duration', '1')
    output, _ = process.communicate(timeout=60)
    assert process.returncode == 0, output
    assert 'run ended' in output and 'steps 1000' in output and 'command timeouts 0' in output


# Once in CI the plant hung after its end-of-run report, not reproduced here since (80 runs);
# such a hang now ends in 14 s with the node's stack in the output (see run_node).
@pytest.mark.flaky(reruns=1, reruns_delay=2)
def test_ctrl_c_stops_every_node(run):
    process = run(139, '--road', 'bump')
    time.sleep(5.0)
    process.send_signal(signal.SIGINT)
    output, _ = process.communicate(timeout=30)
    assert process.returncode == 0, output
    assert 'did not stop' not in output


def test_ctrl_c_while_starting_leaves_no_node_behind(run):
    process = run(142, '--road', 'bump')
    end = time.monotonic() + 30.0
    while not node_processes(142) and time.monotonic() < end:
        time.sleep(0.01)
    assert node_processes(142), 'sus up started no node within 30 s'
    process.send_signal(signal.SIGINT)
    try:
        process.wait(timeout=30)
    finally:
        left = node_processes(142)
        for pid in left:   # they would hold the output pipe open
            os.kill(pid, signal.SIGKILL)
    assert left == []
    assert 'sus up: stopping' in process.communicate(timeout=30)[0]


def test_a_failing_node_fails_the_run(run, tmp_path):
    params = tmp_path / 'bad.yaml'
    params.write_text('/**:\n  ros__parameters:\n    vehicle:\n      track_width_m: -1.0\n')
    process = run(140, '--params-file', str(params), '--duration', '1')
    output, _ = process.communicate(timeout=60)
    assert process.returncode == 1, output
    assert 'plant: error:' in output and 'track_width_m' in output
    assert 'sus up: error: plant exited with status 2' in output


def test_a_recorder_that_dies_stops_the_run_at_once(run, tmp_path):
    bag = tmp_path / 'bag'
    process = run(172, '--record', str(bag), '--road', 'bump')   # until stopped
    end = time.monotonic() + 60.0
    while not list(bag.glob('*.mcap')) and time.monotonic() < end:
        time.sleep(0.1)
    time.sleep(2.0)
    recorders = node_processes(172, recorder=True)
    assert len(recorders) == 1, recorders
    os.kill(recorders[0], signal.SIGKILL)
    killed = time.monotonic()
    output, _ = process.communicate(timeout=60)
    # The run had no end of its own: it ended because the recorder did (stopping the nodes
    # takes seconds on a loaded machine).
    assert time.monotonic() - killed < 30.0
    assert process.returncode == 1, output
    assert f'sus up: error: the recorder ended during the run (status -9); {bag} holds what ' \
           f'it wrote until then' in output
    assert node_processes(172) == []


# sus up's node must discover the other run within its DISCOVERY_S: once, with the host
# taking 35 % of the CPU, it discovered nothing (not even its own run's /diagnostics) for 4 s;
# a third of the time, until config/fastdds.xml shortened the nodes' announcement period.
@pytest.mark.timed
def test_a_domain_with_a_run_on_it_is_refused(run, start_node, recorder):
    # A plant waiting for its road: on the graph, publishing nothing yet. Its start takes
    # seconds on a loaded machine, so the test waits until it is seen.
    start_node('plant', 225, '-p', 'realtime_priority:=0')
    looking = recorder(225, {SUSPENSION_TOPIC: JointState})
    looking.wait_for_publishers([SUSPENSION_TOPIC])
    process = run(225, '--duration', '2')
    output, _ = process.communicate(timeout=60)
    assert process.returncode == 2, output
    assert output.splitlines() == [
        'sus up: error: ROS domain 225 has a run on it already (suspension/state is published '
        'by /plant): give this one a --domain-id of its own, or stop that one']


@pytest.mark.timed
def test_a_node_is_seen_well_within_the_time_sus_up_looks(start_node, recorder):
    # Without config/fastdds.xml's announcement period, a third of the participants that
    # started beside a node saw it only at its next periodic announcement, up to 3 s later.
    start_node('plant', 227, '-p', 'realtime_priority:=0')
    recorder(227, {}).wait_for_publishers([SUSPENSION_TOPIC])
    delays = []
    for _ in range(6):
        looking = Recorder(227, {}, 'looking')
        started = time.monotonic()
        looking.wait_for_publishers([SUSPENSION_TOPIC], DISCOVERY_S)
        delays.append(time.monotonic() - started)
        looking.close()
    assert max(delays) < DISCOVERY_S / 2, delays


def test_a_run_stops_at_once_when_another_comes_onto_its_domain(run, start_node):
    process = run(226, '--quiet')   # until stopped
    time.sleep(8.0)
    assert process.poll() is None, process.communicate()[0]
    # A plant of a run started by a tool (a run id), as another host's sus up starts one: it
    # does not look before it starts, a plant started by hand would (test_nodes_another_run).
    start_node('plant', 226, '-p', 'realtime_priority:=0', '-p', 'wait_for_controller:=false',
               run_id='20261221T000000-0ther0')
    output, _ = process.communicate(timeout=60)
    assert process.returncode == 1, output
    # The newcomer may be seen before its name is.
    assert re.search(r'^sus up: error: another run came onto ROS domain 226 \(suspension/state '
                     r'is published by /plant, (/plant|a node not yet named)\); this one stopped$',
                     output, re.MULTILINE), output


# A plant of another run, as one on another host looks: no domain claim of this host
# reaches it, its /diagnostics does.
FOREIGN_PLANT = '''
import time
import rclpy
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from sus.topics import DIAGNOSTICS_TOPIC, LOOP_STATUS, LoopStatus
rclpy.init()
node = rclpy.create_node('plant', namespace='/elsewhere')
publisher = node.create_publisher(DiagnosticArray, DIAGNOSTICS_TOPIC, 10)
status = DiagnosticStatus(name=LOOP_STATUS, hardware_id='plant', message='ok', values=[
    KeyValue(key=LoopStatus.KEYS['run_id'], value='20261221T000000-0ther0')])
while True:
    publisher.publish(DiagnosticArray(status=[status]))
    time.sleep(0.2)
'''


def test_a_plant_of_another_run_is_refused_by_its_run_id(run, recorder):
    from diagnostic_msgs.msg import DiagnosticArray

    from sus.topics import DIAGNOSTICS_TOPIC

    # Announcing itself as often as a sus node does (the suite's processes have sus's Fast
    # DDS profile: test/conftest.py).
    foreign = subprocess.Popen([sys.executable, '-c', FOREIGN_PLANT],
                               env=ros_environment(217), start_new_session=True)
    try:
        recorder(217, {DIAGNOSTICS_TOPIC: DiagnosticArray}).wait_for_publishers(
            [DIAGNOSTICS_TOPIC])
        process = run(217, '--duration', '2')
        output, _ = process.communicate(timeout=60)
    finally:
        foreign.kill()
        foreign.wait()
    assert process.returncode == 2, output
    assert output.splitlines() == [
        'sus up: error: ROS domain 217 has a run on it already (the plant of run '
        '20261221T000000-0ther0): give this one a --domain-id of its own, or stop that one']


def test_the_run_id_is_said_by_sus_up_and_the_plant_and_kept_in_the_bag(run, tmp_path):
    from sus.bag.reader import Bag
    from sus.diagnostics import StatusWatcher
    from sus.topics import DIAGNOSTICS_TOPIC, LoopStatus

    bag = tmp_path / 'bag'
    process = run(218, '--mode', 'lockstep', '--duration', '0.5', '--record', str(bag))
    output, _ = process.communicate(timeout=120)
    assert process.returncode == 0, output
    run_id = re.search(r'^sus up: run (\d{8}T\d{6}-[0-9a-f]{6}) on ROS domain 218$', output,
                       re.MULTILINE).group(1)
    assert f'for 500 steps, run {run_id}' in output
    recorded = Bag(bag)
    assert recorded.custom['run_id'] == run_id
    watcher = StatusWatcher()
    loop_statuses = [status for _, message in recorded.decoded([DIAGNOSTICS_TOPIC])
                     for status in watcher.feed(message) if isinstance(status, LoopStatus)]
    assert loop_statuses and {status.run_id for status in loop_statuses} == {run_id}


def test_sus_switch_asks_the_runs_sus_up(run, start_node):
    """sus switch of the user who started the run is carried out by sus up's node, which
    has discovered the run, instead of joining the domain (sus.run_control)."""
    process = run(173, '--mode', 'realtime', '--road', 'bump')   # until stopped
    for line in process.stdout:
        if 'running in realtime mode' in line:
            break
    start_node('controller', 173, '-r', '__node:=hand', '-p', 'law:=passive',
               '-p', 'initial_state:=inactive', '-p', 'realtime_priority:=0', run_id=None)
    switch = subprocess.run([sys.executable, '-m', 'sus.cli.main', 'switch', '--to', 'hand',
                             '--domain-id', '173'], env=ros_environment(0),
                            capture_output=True, text=True, timeout=120)
    process.send_signal(signal.SIGINT)
    output, _ = process.communicate(timeout=60)
    assert switch.returncode == 0, switch.stdout + switch.stderr + output
    active, swap = switch.stdout.splitlines()
    assert active == f'sus switch: /hand active, /controller inactive (by sus up, pid ' \
                     f'{process.pid})'
    assert re.fullmatch(r'plant: swap /controller -> /hand at step \d+, gap \d+ steps', swap)
    assert process.returncode == 0, output
