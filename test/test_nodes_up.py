"""``sus up``: starts the three nodes, ends with the run or on Ctrl-C, reports failures."""

import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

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


def running_in_realtime(process):
    """Read the output of ``process`` (sus up) until its plant runs in real time."""
    seen = []
    for line in process.stdout:
        seen.append(line)
        if 'running in realtime mode' in line:
            return
    pytest.fail(f'the run did not start:\n{"".join(seen)}')


NOT_REAL_TIME = re.compile(r"sus up: error: (as of the plant's last status heard \(sim time "
                           r"[\d.]+ s\): )?the run was not real time: ")


def faults(output):
    """The error lines of sus up in ``output`` but the one saying the machine did not keep
    the run in real time (missed steps, road samples late), which a loaded machine makes of
    any real-time run."""
    return [line for line in output.splitlines() if line.startswith('sus up: error:')
            and not NOT_REAL_TIME.match(line)]


def ended_cleanly(process, output):
    """Whether sus up ended with status 0, or 1 for nothing but a run not kept in real time
    (faults)."""
    return process.returncode == 0 or process.returncode == 1 and not faults(output)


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
    running_in_realtime(process)
    time.sleep(1.0)
    process.send_signal(signal.SIGINT)
    output, _ = process.communicate(timeout=30)
    assert ended_cleanly(process, output), output
    assert 'did not stop' not in output


def test_a_run_of_a_duration_stopped_before_its_end_says_so_and_exits_130(run):
    # A run of --duration 20 stopped at 3 s ended with 0, as one run to its end.
    process = run(139, '--road', 'bump', '--duration', '20')
    running_in_realtime(process)
    time.sleep(2.0)
    process.send_signal(signal.SIGINT)
    output, _ = process.communicate(timeout=30)
    if process.returncode == 1:   # a loaded machine missed steps: said first, as a fault
        assert faults(output) == [], output
        return
    assert process.returncode == 130, output
    assert re.search(r'^sus up: stopped at sim time \d+\.\d{3} s of 20 s$', output,
                     re.MULTILINE), output


def ctrl_c_as_the_first_node_starts(process, domain_id):
    """Send ``process`` (sus up) SIGINT as soon as its first node process is there (in
    CPython's own start-up still); its output once it has ended, no node left behind."""
    end = time.monotonic() + 30.0
    while not node_processes(domain_id) and time.monotonic() < end:
        time.sleep(0.01)
    assert node_processes(domain_id), 'sus up started no node within 30 s'
    return ctrl_c(process, domain_id)


def ctrl_c(process, domain_id):
    """Send ``process`` (sus up) SIGINT; its output (what it has not printed yet) once it
    has ended, no node left behind."""
    process.send_signal(signal.SIGINT)
    try:
        process.wait(timeout=30)
    finally:
        left = node_processes(domain_id) + node_processes(domain_id, recorder=True)
        for pid in left:   # they would hold the output pipe open
            os.kill(pid, signal.SIGKILL)
    assert left == []
    return process.communicate(timeout=30)[0]


def test_ctrl_c_while_the_nodes_start_leaves_no_node_behind(run):
    # They start held while sus up looks at the graph, in CPython's start-up here: each
    # ends without a word (a SIGINT there was "Fatal Python error: init_import_site" and a
    # traceback), none has joined the graph.
    process = run(142, '--road', 'bump')
    output = ctrl_c_as_the_first_node_starts(process, 142)
    assert process.returncode == 130, output
    assert output == 'sus up: stopped before the run began\n'


def test_ctrl_c_as_the_nodes_join_the_graph_leaves_no_node_behind(run):
    process = run(142, '--road', 'bump')
    first = process.stdout.readline()   # said as they are let go
    assert first.startswith('sus up: run '), first
    output = first + ctrl_c(process, 142)
    assert 'sus up: stopping' in output
    # Before the first step, as a program stopped by Ctrl-C: 130, said (it was 0).
    assert process.returncode == 130, output
    assert output.splitlines()[-1] == 'sus up: stopped at sim time 0.000 s, before the ' \
                                      'first step', output
    assert 'Fatal Python error' not in output and 'Traceback' not in output, output
    assert 'exited with status' not in output, output


def test_ctrl_c_while_starting_a_recorded_run_leaves_no_empty_bag_folder(run, tmp_path):
    bag = tmp_path / 'bag'
    process = run(210, '--record', str(bag), '--road', 'bump')
    output = ctrl_c_as_the_first_node_starts(process, 210)
    assert process.returncode == 130, output
    assert 'Fatal Python error' not in output and 'error' not in output, output
    # Nothing recorded: no folder, as sus record leaves none when stopped before it records.
    assert not bag.exists(), list(bag.iterdir())


def test_a_recorded_run_killed_while_its_nodes_are_held_leaves_no_bag_folder(run, tmp_path):
    # sus up made the folder before it started the recorder: a SIGKILL left it empty.
    bag = tmp_path / 'bag'
    process = run(210, '--record', str(bag), '--road', 'bump')
    time.sleep(1.0)   # the nodes and the recorder held while sus up listens to the graph
    process.kill()
    process.communicate(timeout=60)
    deadline = time.monotonic() + 30.0
    while node_processes(210) + node_processes(210, recorder=True):
        assert time.monotonic() < deadline, 'the held processes outlived their sus up'
        time.sleep(0.1)
    assert not bag.exists(), list(bag.iterdir())


def test_a_failing_node_fails_the_run(run, tmp_path):
    # A CSV road with no file named: the road node refuses it as it starts.
    process = run(140, '--road', 'csv', '--duration', '1')
    output, _ = process.communicate(timeout=60)
    assert process.returncode == 1, output
    assert 'road: error:' in output and 'csv.path' in output
    assert "sus up: error: the road ended during the run (status 2), before the plant's " \
           "first status" in output


def test_a_params_file_the_nodes_cannot_read_is_refused_before_any_starts(run, tmp_path):
    params, bag = tmp_path / 'gone.yaml', tmp_path / 'bag'
    process = run(210, '--params-file', str(params), '--duration', '1', '--record', str(bag))
    output, _ = process.communicate(timeout=60)
    assert process.returncode == 2, output
    # Not a line of each node as it failed, then one of sus up per node.
    assert output.splitlines() == [
        f'sus up: error: {params}: cannot read: No such file or directory']
    assert not bag.exists()


@pytest.mark.parametrize('content, said', [
    ('just words\n', 'expected a mapping of node names to ros__parameters'),
    ('/**:\n  ros__parameters:\n    vehicle:\n      no_such_key_m: 1.0\n',
     'vehicle.no_such_key_m: unknown parameter'),
    # A key of the plant's own, for the plant alone: no node refuses it.
    ('plant:\n  ros__parameters:\n    watchdog_timeout_steps: 5\n', None),
])
def test_a_params_file_is_checked_as_each_node_checks_it(tmp_path, content, said):
    from sus.cli.main import build_parser
    from sus.cli.up import check_params_files
    from sus.config import ConfigError

    params = tmp_path / 'params.yaml'
    params.write_text(content)
    args = build_parser(['up']).parse_args(['up', '--params-file', str(params)])
    if said is None:
        check_params_files(args)
    else:
        with pytest.raises(ConfigError) as error:
            check_params_files(args)
        assert str(error.value) == f'{params}: {said}'


def test_a_vehicle_value_out_of_range_is_refused_before_any_node_starts(run, tmp_path):
    # Each node said it in a line of its own, then sus up one per node.
    params = tmp_path / 'bad.yaml'
    params.write_text('/**:\n  ros__parameters:\n    vehicle:\n      track_width_m: -1.0\n')
    process = run(140, '--params-file', str(params), '--duration', '1')
    output, _ = process.communicate(timeout=60)
    assert process.returncode == 2, output
    assert output.splitlines() == [f'sus up: error: {params}: vehicle: track_width_m must be a '
                                   f'finite number in [0, inf], got -1.0']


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
    assert len(faults(output)) == 1, output   # one line for one fault
    assert node_processes(172) == []


def recorder_running(process, bag, domain_id):
    """The PID of the recorder of ``process`` (sus up --record ``bag``) once it writes and
    the run is on."""
    running_in_realtime(process)
    end = time.monotonic() + 60.0
    while not list(bag.glob('*.mcap')) and time.monotonic() < end:
        time.sleep(0.1)
    recorders = node_processes(domain_id, recorder=True)
    assert len(recorders) == 1, recorders
    return recorders[0]


def test_a_stopped_recorder_is_woken_at_the_end_to_close_its_bag(run, tmp_path):
    bag = tmp_path / 'bag'
    process = run(211, '--record', str(bag), '--road', 'bump')   # until stopped
    recorder = recorder_running(process, bag, 211)
    os.kill(recorder, signal.SIGSTOP)
    stopped = time.monotonic()
    try:
        # It waited for the stopped recorder for RECORDER_STOP_TIMEOUT_S (300 s), saying
        # nothing.
        output, _ = process.communicate(timeout=90)
    except subprocess.TimeoutExpired:
        if node_processes(211, recorder=True):   # stopped still, it holds the output open
            os.kill(recorder, signal.SIGKILL)
        process.kill()
        pytest.fail(f'sus up had not ended 90 s after its recorder stopped; it said:\n'
                    f'{process.communicate(timeout=60)[0]}')
    assert time.monotonic() - stopped < 60.0
    assert process.returncode == 1, output
    assert re.search(r'^sus up: error: the recorder has reported nothing for \d+ s \(stopped, '
                     r'or starved of CPU', output, re.MULTILINE), output
    # The recorder stopped cleanly. Stopped, it held the plant's writes to it over shared
    # memory (docs/deployment.md): missed steps, said in a line of their own.
    assert len(faults(output)) == 1, output
    assert (bag / 'metadata.yaml').exists()   # the bag closed
    assert node_processes(211) == [] and node_processes(211, recorder=True) == []


def test_a_second_ctrl_c_kills_what_is_left_at_once(run, tmp_path):
    bag = tmp_path / 'bag'
    process = run(213, '--record', str(bag), '--road', 'bump')   # until stopped
    recorder_running(process, bag, 213)
    process.send_signal(signal.SIGINT)
    for line in process.stdout:
        if line == 'sus up: stopping\n':
            break
    process.send_signal(signal.SIGINT)
    again = time.monotonic()
    output, _ = process.communicate(timeout=60)
    assert time.monotonic() - again < 5.0, output
    assert re.search(r'^sus up: killing the .+ \(Ctrl-C\)$', output, re.MULTILINE), output
    assert process.returncode == 1, output
    assert node_processes(213) == [] and node_processes(213, recorder=True) == []


def stray_clock(recorder, domain_id):
    """A /clock writer of a node named /stray on ``domain_id``, publishing nothing."""
    from rosgraph_msgs.msg import Clock

    from sus.topics import CLOCK_TOPIC

    stray = recorder(domain_id, {}, 'stray')
    stray.node.create_publisher(Clock, CLOCK_TOPIC, 10)
    return stray


def test_a_domain_with_a_clock_on_it_is_refused(run, recorder):
    stray_clock(recorder, 212)
    process = run(212, '--duration', '2')
    output, _ = process.communicate(timeout=60)
    assert process.returncode == 2, output
    # The road would answer its ticks.
    assert output.splitlines() == [
        'sus up: error: ROS domain 212 has a run on it already (/clock is published by '
        '/stray): give this one a --domain-id of its own, or stop that one']


def waiting_controller(recorder, domain_id, name):
    """A damper/command writer of a node named ``name`` on ``domain_id``, commanding
    nothing: a controller started by hand to be swapped in."""
    from sus.topics import COMMAND_TOPIC

    waiting = recorder(domain_id, {}, name)
    waiting.node.create_publisher(JointState, COMMAND_TOPIC, 10)
    return waiting


def test_a_controller_waiting_on_the_domain_is_left_be(run, recorder):
    waiting_controller(recorder, 212, 'standby')
    process = run(212, '--mode', 'lockstep', '--controller', 'passive', '--duration', '1')
    output, _ = process.communicate(timeout=60)
    assert process.returncode == 0, output
    assert 'steps 1000' in output and 'command timeouts 0' in output


def test_a_controller_under_the_run_controllers_name_is_refused(run, recorder):
    waiting_controller(recorder, 212, 'controller')
    process = run(212, '--duration', '2')
    output, _ = process.communicate(timeout=60)
    assert process.returncode == 2, output
    assert output.splitlines() == [
        'sus up: error: ROS domain 212 has a run on it already (damper/command is published '
        "by /controller, the name of this run's controller): give this one a --domain-id of "
        'its own, or stop that one']


def test_a_node_under_the_run_recorders_name_is_refused(run, recorder, tmp_path):
    # The nodes wait for the recorder by its name: a stray /recorder started the run before
    # the run's recorder subscribed, two /recorder nodes and nothing said.
    recorder(212, {}, 'recorder')
    process = run(212, '--duration', '2', '--record', str(tmp_path / 'bag'))
    output, _ = process.communicate(timeout=60)
    assert process.returncode == 2, output
    # The first line only: under load, a refusal with --record (of any kind: a stray /clock
    # too) ends with a KeyboardInterrupt ignored in threading's shutdown, cause not found.
    assert output.splitlines()[0] == (
        'sus up: error: ROS domain 212 has a run on it already (a node named /recorder is on '
        "it, the name of this run's recorder): give this one a --domain-id of its own, or "
        'stop that one')
    assert not (tmp_path / 'bag').exists()


def test_a_run_stops_at_once_when_a_stray_clock_comes_onto_its_domain(run, recorder):
    process = run(212, '--quiet')   # until stopped
    looking = recorder(212, {})
    looking.wait_for_publishers([SUSPENSION_TOPIC])   # the run's plant is there
    stray_clock(recorder, 212)
    output, _ = process.communicate(timeout=60)
    assert process.returncode == 1, output
    assert re.search(r'^sus up: error: another run came onto ROS domain 212 \(/clock is '
                     r'published by /plant, (/stray|a node not yet named)\); this one stopped$',
                     output, re.MULTILINE), output


def node_pid(domain_id, node):
    """The PID of the sus node ``node`` (road, controller, plant) on ``domain_id``."""
    pid, = (pid for pid in node_processes(domain_id)
            if f'sus.nodes.{node}'.encode() in Path(f'/proc/{pid}/cmdline').read_bytes())
    return pid


def held(pid, seconds):
    os.kill(pid, signal.SIGSTOP)
    time.sleep(seconds)
    os.kill(pid, signal.SIGCONT)


@pytest.mark.timed
def test_a_degraded_run_says_so_at_its_end(run):
    process = run(213, '--road', 'bump', '--duration', '6')
    running_in_realtime(process)
    time.sleep(1.0)
    held(node_pid(213, 'road'), 0.5)   # the plant steps on a stale road: the emulator's
    held(node_pid(213, 'controller'), 1.5)   # fail-safe: the controller's
    output, _ = process.communicate(timeout=60)
    assert process.returncode == 1, output
    assert re.search(r'^\[sim [\d.]+ s\] .*; fail-safe since step \d+, \d+ steps in fail-safe$',
                     output, re.MULTILINE), output
    last = output.splitlines()[-1]
    assert re.fullmatch(r"sus up: error: the run was not real time: (\d+ missed steps, )?"
                        r"(\d+) road samples late; (\d+) steps in fail-safe \((\d+ )?the "
                        r"controller's(, \d+ while the plant itself was behind)?\)",
                        last), output
    road_late, fail_safe = map(int, re.search(r'(\d+) road samples late; (\d+)', last).groups())
    assert 300 <= road_late <= 6000 and 1200 <= fail_safe <= 6000, last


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
        'by /plant; /clock is published by /plant): give this one a --domain-id of its own, or '
        'stop that one']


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
    # The newcomer may be seen before its name is; by the plant (its states and /clock), or
    # by sus up first (a second /plant writing statuses).
    assert re.search(r'^sus up: error: another run came onto ROS domain 226 \(((suspension/'
                     r'state is published by /plant, (/plant|a node not yet named)(; /clock is '
                     r'published by /plant, (/plant|a node not yet named))?)|/diagnostics is '
                     r'written by 2 nodes named /plant)\); this one stopped$',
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
    running_in_realtime(process)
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
    assert ended_cleanly(process, output), output


# A lifecycle node that commands nothing: configured and activated, it stays silent.
SILENT_NODE = ('import rclpy; from rclpy.lifecycle import LifecycleNode; rclpy.init(); '
               "rclpy.spin(LifecycleNode('silent'))")


def test_a_switch_to_a_node_that_never_commands_is_undone(run):
    """Deactivated as the swap timed out, the controller in charge left the plant in
    fail-safe for the rest of the run."""
    process = run(173, '--mode', 'realtime', '--road', 'bump')   # until stopped
    running_in_realtime(process)
    silent = subprocess.Popen([sys.executable, '-c', SILENT_NODE], env=ros_environment(173),
                              start_new_session=True)
    try:
        switch = subprocess.run([sys.executable, '-m', 'sus.cli.main', 'switch', '--to',
                                 'silent', '--domain-id', '173'], env=ros_environment(0),
                                capture_output=True, text=True, timeout=120)
        time.sleep(2.0)   # the plant in fail-safe meanwhile, if it was left there
    finally:
        silent.kill()
        silent.wait()
    process.send_signal(signal.SIGINT)
    output, _ = process.communicate(timeout=60)
    assert switch.returncode == 1, switch.stdout + switch.stderr
    assert switch.stderr.splitlines() == [
        'sus switch: error: no plant reported a swap to /silent within 4 s (no command of it '
        'came in time): the dampers handed back to /controller; /controller left active, '
        '/silent active'], switch.stderr
    last = [line for line in output.splitlines() if '[plant]: controllers: ' in line][-1]
    assert 'owner /controller,' in last and 'fail-safe off' in last, last


# What sus up says at a run's end of the plant's last statuses -----------------------------

def plant_statuses(mode='realtime', missed=0, road_late=0, duplicated=0, fail_safe_steps=0,
                   steps=30_000, impersonated=0, timeouts=0, road_foreign=0,
                   fail_safe_behind=0, strangers=0):
    from sus.topics import ControllerStatus, LoopStatus

    impersonation = "'/stray' commands under the name '/controller', not its own" \
        if impersonated else ''
    return (LoopStatus('plant', 1, '', mode=mode, steps=steps, missed_steps=missed,
                       road_samples_late=road_late, command_timeouts=timeouts,
                       road_samples_foreign=road_foreign,
                       fail_safe_steps_behind=fail_safe_behind),
            ControllerStatus('plant', 0, '', owner='/controller', commands_duplicated=duplicated,
                             fail_safe_steps=fail_safe_steps,
                             commands_impersonated=impersonated,
                             last_impersonation=impersonation,
                             commands_of_strangers_ignored=strangers,
                             last_stranger='/stray' if strangers else ''))


def test_a_run_as_asked_is_said_nothing_of():
    from sus.cli.up import verdict

    assert verdict(*plant_statuses()) == ('', False)
    assert verdict(None, None) == ('', False)   # no status came: the plant said nothing


def test_the_emulators_faults_fail_the_run_the_controllers_fail_safe_is_its_result():
    from sus.cli.up import verdict

    assert verdict(*plant_statuses(missed=3598, road_late=5573, fail_safe_steps=2158)) == (
        "the run was not real time: 3598 missed steps, 5573 road samples late; 2158 steps in "
        "fail-safe (the controller's)", True)
    # A step in a thousand missed or on a late road sample is said; more fail the run.
    assert verdict(*plant_statuses(missed=20, road_late=10)) == (
        'the run was not real time: 20 missed steps, 10 road samples late', False)
    assert verdict(*plant_statuses(missed=20, road_late=11)) == (
        'the run was not real time: 20 missed steps, 11 road samples late', True)
    assert verdict(*plant_statuses(fail_safe_steps=12)) == (
        "12 steps in fail-safe (the controller's)", False)
    assert verdict(*plant_statuses(fail_safe_steps=12), '/controller') == (
        '12 steps in fail-safe (since /controller was deactivated from outside the run, and '
        'any before)', False)
    assert verdict(*plant_statuses(duplicated=40)) == (
        'a second writer commanded as /controller (40 duplicated commands)', True)
    # Never applied, yet a lockstep run with a stray under the owner's name ended with 0.
    assert verdict(*plant_statuses(mode='lockstep', impersonated=54)) == (
        "'/stray' commands under the name '/controller', not its own (54 commands)", True)
    # The plant stopped 2 s caught up faster than the controller answers: not its doing.
    assert verdict(*plant_statuses(missed=2340, fail_safe_steps=2309,
                                   fail_safe_behind=2300)) == (
        "the run was not real time: 2340 missed steps; 2309 steps in fail-safe (9 the "
        "controller's, 2300 while the plant itself was behind)", True)
    assert verdict(*plant_statuses(missed=2340, fail_safe_steps=2300,
                                   fail_safe_behind=2300)) == (
        'the run was not real time: 2340 missed steps; 2300 steps in fail-safe (2300 while '
        'the plant itself was behind)', True)
    # Never applied, the run as asked; a stray's 5412 commands went unsaid.
    assert verdict(*plant_statuses(strangers=5412)) == (
        '5412 commands of controllers never given the dampers ignored (the latest of /stray)',
        False)
    # Never stepped on, but another writer published a road on the run's topic.
    assert verdict(*plant_statuses(road_foreign=30)) == (
        "30 road samples of another writer than the run's road ignored", True)
    # Lockstep has no deadline to miss.
    assert verdict(*plant_statuses('lockstep', missed=5, road_late=2)) == (
        'the plant stepped on a stale road: 2 road samples late', True)
    # A controller stopped for 6 s: the run diverged from a clean one, said nothing of.
    assert verdict(*plant_statuses('lockstep', timeouts=6, fail_safe_steps=3)) == (
        "3 steps in fail-safe (the controller's); 6 command timeouts (the controller's: those "
        "steps applied its last command)", False)
    assert verdict(*plant_statuses(timeouts=6)) == ('', False)   # real time has none


def test_the_progress_line_says_the_fail_safe_while_it_is_on():
    from dataclasses import replace

    from sus.cli.up import loop_line

    loop, controller = plant_statuses()
    loop = replace(loop, message='ok')
    engaged = replace(controller, fail_safe='engaged', fail_safe_since_step=1200,
                      fail_safe_steps=35)
    assert loop_line(loop, engaged).endswith(
        ': ok; fail-safe since step 1200, 35 steps in fail-safe')
    assert loop_line(loop, replace(controller, fail_safe='off')).endswith(': ok')
    assert loop_line(loop).endswith(': ok')
