"""``sus up`` against a hostile pass: a bystander ending a node, a writer forging the plant's
statuses, a stop in its first second, the end lines of a run that went wrong twice."""

import os
import re
import signal
import subprocess
import sys
import time

import pytest
from lifecycle_msgs.msg import State, Transition, TransitionEvent
from node_processes import node_processes, ros_environment
from test_nodes_up import FOREIGN_PLANT, ended_cleanly, faults, held, running_in_realtime, sus_up

from sus.topics import DIAGNOSTICS_TOPIC, PUBLISHED, status_name

# This file's ROS domains: 182, 183, 184.


@pytest.fixture
def run():
    started = []

    def start(*args, **popen_args):
        if popen_args:
            process = subprocess.Popen(
                [sys.executable, '-m', 'sus.cli.main', 'up', '--domain-id', str(args[0]),
                 *args[1:]], env=ros_environment(0), stdout=subprocess.PIPE,
                stderr=subprocess.STDOUT, text=True, start_new_session=True, **popen_args)
        else:
            process = sus_up(*args)
        started.append(process)
        return process

    yield start
    for process in started:
        if process.poll() is None:
            process.kill()
        process.communicate()


# F2: a node of the run that ends during it fails the run, whatever its status ------------

def bystanders_transition(process, recorder, domain_id, transition, goal):
    """Start a run's ``process``, then have a node of a bystander's ask its controller for
    the lifecycle ``transition`` (its id) to state ``goal`` (its id); when it was done
    (monotonic).

    Done is the controller's answer or its transition event into ``goal``: a service drops
    its answer while it has not matched the caller's reply reader, which under load took
    longer than the second a shut-down controller lingers (no answer in three attempts),
    and a request sent again would ask a second transition.
    """
    from lifecycle_msgs.srv import ChangeState

    running_in_realtime(process)
    bystander = recorder(domain_id, {}, 'bystander')
    events = []
    bystander.node.create_subscription(TransitionEvent, '/controller/transition_event',
                                       lambda event: events.append(event.goal_state.id), 10)
    client = bystander.node.create_client(ChangeState, '/controller/change_state')
    assert bystander.spin_until(
        lambda: client.service_is_ready()
        and bystander.node.count_publishers('/controller/transition_event'), 30.0), \
        'no /controller/change_state'
    request = ChangeState.Request()
    request.transition.id = transition
    answer = client.call_async(request)
    assert bystander.spin_until(lambda: answer.done() or goal in events, 30.0), transition
    assert goal in events or answer.result().success, transition
    return time.monotonic()


def test_a_controller_shut_down_by_a_bystander_fails_the_run(run, recorder):
    process = run(182, '--road', 'bump', '--controller', 'passive', '--duration', '30')
    shut_down = bystanders_transition(process, recorder, 182,
                                      Transition.TRANSITION_ACTIVE_SHUTDOWN,
                                      State.PRIMARY_STATE_FINALIZED)
    output, _ = process.communicate(timeout=60)
    # It exited 0 and the plant spent the rest of the 30 s in fail-safe, exit 0.
    assert time.monotonic() - shut_down < 20.0, output
    assert process.returncode == 1, output
    assert re.search(r'^sus up: error: the controller ended during the run \(status 0\) at sim '
                     r'time [\d.]+ s$', output, re.MULTILINE), output
    assert len(faults(output)) == 1, output
    assert node_processes(182) == []


def test_a_controller_deactivated_by_a_bystander_is_said_at_once_and_fails_the_run(run,
                                                                                  recorder):
    process = run(183, '--road', 'bump', '--controller', 'passive', '--duration', '8')
    bystanders_transition(process, recorder, 183, Transition.TRANSITION_DEACTIVATE,
                          State.PRIMARY_STATE_INACTIVE)
    # Said at its end as the controller's fail-safe steps, exit 0. The run goes on: the
    # plant's fail-safe is what such a user may be trying out.
    seen = []
    for line in process.stdout:
        seen.append(line)
        if line.startswith('sus up: error: '):
            break
    assert seen[-1] == (
        'sus up: error: /controller was deactivated from outside this run (a lifecycle '
        'transition by another process; sus switch goes through this sus up): the plant '
        'applies the fail-safe current until a controller commands\n'), ''.join(seen)
    output, _ = process.communicate(timeout=60)
    assert process.returncode == 1, output
    assert 'steps 8000' in output and faults(output) == [], output
    assert re.search(r'^sus up: .*\b\d+ steps in fail-safe \((\d+ )?since /controller was '
                     r'deactivated from outside the run, and any before(, \d+ while the plant '
                     r'itself was behind)?\)$', output, re.MULTILINE), output


@pytest.mark.alone
def test_a_controller_deactivated_while_sus_up_was_stopped_is_said_and_fails_the_run(run,
                                                                                    recorder):
    # Its transition event went to the participant sus up left: exit 0, and the fail-safe
    # said to be the controller's.
    from lifecycle_msgs.srv import ChangeState

    process = run(183, '--road', 'bump', '--controller', 'passive', '--duration', '14')
    running_in_realtime(process)
    bystander = recorder(183, {}, 'bystander')
    client = bystander.node.create_client(ChangeState, '/controller/change_state')
    assert bystander.spin_until(client.service_is_ready, 30.0), 'no /controller/change_state'
    for line in process.stdout:
        if line.startswith('[sim '):
            break   # the run's plant heard
    os.kill(process.pid, signal.SIGSTOP)
    try:
        time.sleep(1.0)
        request = ChangeState.Request()
        request.transition.id = 4   # deactivate
        answer = bystander.call(client, request, attempts=3)
        assert answer is not None and answer.success
        time.sleep(2.0)
    finally:
        os.kill(process.pid, signal.SIGCONT)
    output, _ = process.communicate(timeout=60)
    assert process.returncode == 1, output
    assert faults(output) == [
        'sus up: error: /controller was deactivated from outside this run (a lifecycle '
        'transition by another process; sus switch goes through this sus up): the plant '
        'applies the fail-safe current until a controller commands'], output
    assert re.search(r'was deactivated from outside the run, and any before(, \d+ while the '
                     r'plant itself was behind)?\)$', output, re.MULTILINE), output


# D1: sus up stopped itself (SIGSTOP, starved) blames no node ------------------------------

@pytest.mark.alone
def test_sus_up_stopped_past_the_lease_hears_the_run_again_and_blames_no_node(run):
    # It said "the plant has reported nothing for 7 s" and stopped a run going well; once
    # past that, in 2 of 7 tries of a 12 s stop it heard nothing of the run any more (the
    # plant ended 5 s later: "the plant ended during the run (status 0) at sim time 1.002 s").
    process = run(184, '--road', 'bump', '--controller', 'passive', '--duration', '14')
    running_in_realtime(process)
    time.sleep(2.0)
    held(process.pid, 7.0)
    output, _ = process.communicate(timeout=60)
    assert faults(output) == [], output
    assert 'steps 14000' in output, output
    heard = [float(sim) for sim in re.findall(r'^\[sim ([\d.]+) s\]', output, re.MULTILINE)]
    assert [sim for sim in heard if 11.0 <= sim < 14.0], output
    assert 'rcl.logging_rosout' not in output, output   # of the second node named sus_up
    # Its progress jumped 7 s without a word.
    assert re.search(r'^sus up: back after [\d.]+ s not running \(stopped, or starved of CPU\), '
                     r'the plant last heard at sim time [\d.]+ s: nothing of the run was watched '
                     r'meanwhile$', output, re.MULTILINE), output


def test_sus_up_not_listening_for_longer_than_rejoin_s_makes_itself_a_new_participant(
        monkeypatch, capfd):
    from sus.cli import up

    progress = up.Progress(ros_environment(184), 'run-1', {}, quiet=True)
    try:
        first = progress.participant
        progress.listened_s -= up.REJOIN_S / 2
        progress.show(0.05)
        assert progress.participant is first
        progress.listened_s -= up.REJOIN_S + 0.5
        progress.show(0.05)
        second = progress.participant
        assert second is not first and progress.node is second.node
        assert progress.switcher.node is second.node
        assert [s.topic_name for s in second.node.subscriptions] == [
            '/controller/transition_event']
        # Left to its lease checks on resuming a while, then closed.
        assert progress.retired[0][0] is first and first.context.ok()
        # rcl warned of a second node named sus_up: "Publisher already registered ...".
        assert 'already registered' not in capfd.readouterr().err
        monkeypatch.setattr(up, 'REFOUND_S', 0.0)
        progress.show(0.05)
        assert progress.retired == [] and not first.context.ok()
        assert progress.participant is second
    finally:
        progress.close()
    assert not second.context.ok()


def test_the_parameter_sets_of_a_run_are_said_at_its_end_but_not_the_refused_ones():
    # Said by each node as it was made, and by bag info; a road stepped 0.95 m by its sets
    # ended with "the run was not real time: 19 missed steps" alone.
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue

    from sus.cli import up

    def said(node, message, key):
        return DiagnosticStatus(name=f'{node}: parameters', message=message,
                                values=[KeyValue(key=key, value='1')])

    progress = up.Progress(ros_environment(184), 'run-1', {}, quiet=True)
    try:
        sets = [said('road', f'pitch_mode.amplitude_m set at run time: 0.05 -> 0.{k}',
                     'pitch_mode.amplitude_m') for k in range(1, 6)]
        refused = said('plant', 'refused a set of fail_safe_current_A to 5.0: read-only',
                       'refused sets')
        progress.on_diagnostics(DiagnosticArray(status=[sets[0], refused]), '/road')
        assert progress.set_at_run_time == [
            'road: pitch_mode.amplitude_m set at run time: 0.05 -> 0.1']
        progress.on_diagnostics(DiagnosticArray(status=sets[1:]), '/road')
        assert up.set_at_run_time(progress) == (
            'road: pitch_mode.amplitude_m set at run time: 0.05 -> 0.1; road: '
            'pitch_mode.amplitude_m set at run time: 0.05 -> 0.2; road: pitch_mode.amplitude_m '
            'set at run time: 0.05 -> 0.3; and 2 more')
    finally:
        progress.close()


def test_a_plant_that_ended_while_sus_up_was_not_listening_is_not_said_to_have_ended_early(
        run):
    # It said "the plant ended during the run (status 0) at sim time 12.002 s" of a plant
    # that had run its 20 s.
    process = run(184, '--road', 'bump', '--controller', 'passive', '--duration', '5')
    running_in_realtime(process)
    time.sleep(2.0)
    held(process.pid, 8.0)
    output, _ = process.communicate(timeout=60)
    assert process.returncode == 1, output
    assert re.search(r'^sus up: error: the plant ended \(status 0\) while sus up was not '
                     r'listening \(for \d+ s: stopped, or starved of CPU\): its last statuses '
                     r'did not come, whether the run was as asked is not known', output,
                     re.MULTILINE), output
    assert len(faults(output)) == 1, output
    # A verdict, if any, is the last status's heard, not the run's.
    assert not re.search(r'^sus up: (error: )?the run was not', output, re.MULTILINE), output


# F3: the plant's statuses count from the run's plant only ---------------------------------

def test_the_plants_statuses_are_taken_from_its_writer_only():
    from diagnostic_msgs.msg import DiagnosticStatus, KeyValue

    from sus.cli.up import plant_statuses_kept
    from sus.topics import CONTROLLER_STATUS, LOOP_STATUS, LoopStatus

    ours = DiagnosticStatus(name=LOOP_STATUS, message='ok', values=[
        KeyValue(key=LoopStatus.KEYS['run_id'], value='run-1')])
    theirs = DiagnosticStatus(name=LOOP_STATUS, message='ok', values=[
        KeyValue(key=LoopStatus.KEYS['run_id'], value='run-2')])
    controller = DiagnosticStatus(name=CONTROLLER_STATUS, message='ok')
    recorder = DiagnosticStatus(name='recorder: /clock', message='1.0 Hz')
    assert plant_statuses_kept([ours, controller], '/plant', 'run-1') == (
        [ours, controller], '', False)
    # A copy of the run id proves nothing: another writer's, or one the graph does not name.
    for writer in ('/faker', '/elsewhere/plant', None):
        assert plant_statuses_kept([ours, controller, recorder], writer, 'run-1') == (
            [recorder], '', True)
    # Another run's plant stops a run, from whichever writer.
    assert plant_statuses_kept([theirs], '/elsewhere/plant', 'run-1') == (
        [], 'the plant of run run-2', False)


# Republishes each status message of the plant, its controller status saying a second
# writer commanded as the owner: a forgery that would fail the run, where the hostile pass's
# (rewritten to "ok") passed a failed one.
FORGER = '''
import rclpy
from diagnostic_msgs.msg import DiagnosticArray, KeyValue
from rclpy.qos import QoSProfile, ReliabilityPolicy
from sus.topics import CONTROLLER_STATUS, DIAGNOSTICS_TOPIC, ControllerStatus
import sys
rclpy.init()
node = rclpy.create_node(sys.argv[1])
publisher = node.create_publisher(DiagnosticArray, DIAGNOSTICS_TOPIC, 10)
KEY = ControllerStatus.KEYS['commands_duplicated']

def forge(message):
    statuses = [s for s in message.status if s.name == CONTROLLER_STATUS]
    if not statuses or any(v.key == KEY and v.value == '40' for v in statuses[0].values):
        return   # not the plant's, or this forger's own
    for status in statuses:
        status.values = [v for v in status.values if v.key != KEY] + [
            KeyValue(key=KEY, value='40')]
    publisher.publish(message)

node.create_subscription(DiagnosticArray, DIAGNOSTICS_TOPIC, forge, 10)
rclpy.spin(node)
'''


def beside_a_forger(run, recorder, name):
    """(sus up, its output) of a 4 s run beside FORGER as a node named ``name``."""
    from diagnostic_msgs.msg import DiagnosticArray

    forger = subprocess.Popen([sys.executable, '-c', FORGER, name],
                              env=ros_environment(183), start_new_session=True)
    try:
        recorder(183, {DIAGNOSTICS_TOPIC: DiagnosticArray}).wait_for_publishers(
            [DIAGNOSTICS_TOPIC])
        process = run(183, '--road', 'bump', '--controller', 'passive', '--duration', '4')
        return process, process.communicate(timeout=90)[0]
    finally:
        forger.kill()
        forger.wait()


def test_a_forger_of_the_plants_statuses_is_ignored(run, recorder):
    process, output = beside_a_forger(run, recorder, 'faker')
    # It was: "sus up: error: a second writer commanded as /controller (40 duplicated
    # commands)", exit 1.
    assert 'duplicated commands' not in output, output
    assert ended_cleanly(process, output), output
    said = [line for line in output.splitlines() if 'ignoring statuses of the plant' in line]
    assert said == ["sus up: ignoring statuses of the plant written by /faker, not by the "
                    "run's /plant"], output


def test_a_forger_named_as_the_plant_stops_the_run(run, recorder):
    # Named plant, its statuses were taken as the plant's: a failed run was judged ok.
    process, output = beside_a_forger(run, recorder, 'plant')
    assert process.returncode == 1, output
    assert re.search(r'^sus up: error: another run came onto ROS domain 183 \(.*/diagnostics '
                     r'is written by 2 nodes named /plant.*\); this one stopped$', output,
                     re.MULTILINE), output


def test_the_dampers_handed_over_from_outside_the_run_stop_it(run, recorder):
    # A bystander's `ros2 param set /plant owner /evil` gave /evil the dampers for the rest
    # of the run, exit 0.
    from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
    from rcl_interfaces.srv import SetParameters

    process = run(182, '--road', 'bump', '--controller', 'passive', '--duration', '30')
    running_in_realtime(process)
    bystander = recorder(182, {}, 'bystander')
    client = bystander.node.create_client(SetParameters, '/plant/set_parameters')
    assert bystander.spin_until(client.service_is_ready, 30.0), 'no /plant/set_parameters'
    request = SetParameters.Request(parameters=[Parameter(name='owner', value=ParameterValue(
        type=ParameterType.PARAMETER_STRING, string_value='/evil'))])
    answer = bystander.call(client, request, timeout=1.0, attempts=10)
    assert answer is not None and answer.results[0].successful, answer
    output, _ = process.communicate(timeout=60)
    assert process.returncode == 1, output
    assert 'sus up: error: the dampers were handed to /evil from outside this run' in output, \
        output


# F6: a stop in sus up's first moments, whatever the inherited disposition -----------------

def ignoring_stops():
    # As a background job of a non-interactive shell starts (SIGINT ignored), SIGTERM too.
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_IGN)


@pytest.mark.parametrize('number, after_s', [
    (signal.SIGINT, 0.3),   # in its imports
    (signal.SIGINT, 1.0),
    (signal.SIGTERM, 2.0),   # while it listens to the graph, at the latest
])
def test_a_stop_before_the_run_began_is_honoured_and_said(run, number, after_s):
    process = run(184, '--road', 'bump', preexec_fn=ignoring_stops)
    time.sleep(after_s)
    process.send_signal(number)
    sent = time.monotonic()
    output, _ = process.communicate(timeout=60)
    # It was lost (the run started and ran on), or honoured in silence with exit 0.
    assert time.monotonic() - sent < 5.0, output
    assert process.returncode == 130, output
    assert output.splitlines() == ['sus up: stopped before the run began'], output
    assert node_processes(184) == [] and node_processes(184, recorder=True) == []


def test_a_stop_at_its_default_in_the_imports_is_said_too(run):
    process = run(184, '--road', 'bump')
    time.sleep(0.3)
    process.send_signal(signal.SIGINT)
    output, _ = process.communicate(timeout=60)
    assert process.returncode == 130, output
    assert output.splitlines() == ['sus up: stopped before the run began'], output


# F8: every verdict is said; a writer the graph does not name forges nothing ---------------

def test_the_end_says_each_process_that_failed_and_nothing_of_a_stop_it_made(tmp_path):
    from sus.cli.up import end_lines

    bag = tmp_path / 'bag'
    bag.mkdir()
    (bag / 'bag_0.mcap').write_bytes(b'')
    codes = {'road': -signal.SIGINT, 'controller': 0, 'plant': 0, 'recorder': -signal.SIGKILL}
    # F10: a recorder killed by a second Ctrl-C left its bag unclosed.
    assert end_lines(codes, {'road', 'controller', 'recorder'}, set(), bag) == [
        f'the recorder was killed (status -9); {bag} was left unclosed, without its '
        f'metadata.yaml (sus bag repair)']
    # A third Ctrl-C, after it had closed the bag: "killed" alone had it taken for unclosed.
    (bag / 'metadata.yaml').write_text('rosbag2_bagfile_information: {}\n')
    assert end_lines(codes, {'road', 'controller', 'recorder'}, set(), bag) == [
        f'the recorder was killed (status -9); {bag} was closed before, with its '
        f'metadata.yaml']
    # A recorder that sus up stopped while it started (130: a KeyboardInterrupt in its
    # imports) took the stop as one: it was "recorder exited with status 130", a fault.
    assert end_lines({'plant': 2, 'recorder': 130}, {'recorder'}, {'plant'}, bag) == []
    # A process that ended by itself with another status than 0, or sus up did not stop.
    assert end_lines({'controller': 1, 'road': 130}, {'controller'}, set()) == [
        'the controller exited with status 1', 'the road exited with status 130']


class _Offer:
    def __init__(self, gid, name, namespace='/'):
        self.endpoint_gid, self.node_name, self.node_namespace = gid, name, namespace


def vetting_recorder(offers):
    """A Recorder with nothing but what _vet uses: the graph's /diagnostics writers
    ``offers``."""
    from sus.nodes.recorder import Recorder

    class Logger:
        def error(self, line):
            pass

        warning = error

    recorder = Recorder.__new__(Recorder)
    recorder._writers, recorder.forged, recorder.reported = {}, [], []
    recorder.get_publishers_info_by_topic = lambda topic: offers
    recorder.get_logger = Logger
    return recorder


def published(node):
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
    from rclpy.serialization import serialize_message

    return serialize_message(DiagnosticArray(status=[
        DiagnosticStatus(name=status_name(node, PUBLISHED), message='1 messages')]))


def test_a_report_of_a_writer_the_graph_does_not_name_is_no_forgery():
    controller, plant, unknown = bytes(16), bytes([1] * 16), bytes([2] * 16)
    recorder = vetting_recorder([_Offer(controller, 'controller'), _Offer(plant, 'plant'),
                                 _Offer(unknown, '_NODE_NAME_UNKNOWN_',
                                        '_NODE_NAMESPACE_UNKNOWN_')])
    recorder._vet(published('controller'), 1, controller)
    # A node stopped past its lease, forgotten by the graph (named unknown on its return),
    # or a GID the graph does not hold (any more): it was "a report under its name that is
    # not its own".
    recorder._vet(published('controller'), 2, unknown)
    recorder._vet(published('controller'), 3, bytes([3] * 16))
    assert recorder.forged == []
    # A writer the graph names as another node is one.
    recorder._vet(published('controller'), 4, plant)
    assert recorder.forged == [(status_name('controller', PUBLISHED), 4, '/plant')]


def test_a_controller_forgotten_by_the_graph_is_known_by_its_name_still():
    controller = bytes(16)
    recorder = vetting_recorder([_Offer(controller, 'controller')])
    recorder._learn_writers(recorder.get_publishers_info_by_topic(DIAGNOSTICS_TOPIC))
    recorder._learn_writers([_Offer(controller, '_NODE_NAME_UNKNOWN_',
                                    '_NODE_NAMESPACE_UNKNOWN_')])
    assert recorder._writer(controller) == ('controller', '/controller')


@pytest.mark.alone
def test_a_run_stopped_by_its_recorder_still_says_its_verdict(run, tmp_path):
    from test_nodes_up import node_pid

    bag = tmp_path / 'bag'
    process = run(183, '--record', str(bag), '--road', 'bump')   # until stopped
    running_in_realtime(process)
    time.sleep(1.0)
    held(node_pid(183, 'controller'), 1.0)   # fail-safe steps: the run's verdict
    recorder, = node_processes(183, recorder=True)
    os.kill(recorder, signal.SIGSTOP)
    foreign = None
    try:
        seen = []
        for line in process.stdout:
            seen.append(line)
            if 'the recorder has reported nothing' in line:
                break
        # While the run stops (its nodes wait for the stopped recorder), another run's
        # plant comes: it was taken as having been there, and the verdict was left out.
        foreign = subprocess.Popen([sys.executable, '-c', FOREIGN_PLANT],
                                   env=ros_environment(183), start_new_session=True)
        output, _ = process.communicate(timeout=120)
        output = ''.join(seen) + output
    finally:
        if process.poll() is None:
            os.kill(recorder, signal.SIGKILL)
        if foreign is not None:
            foreign.kill()
            foreign.wait()
    assert process.returncode == 1, output
    assert re.search(r'^sus up: error: the recorder has reported nothing for \d+ s', output,
                     re.MULTILINE), output
    assert re.search(r"^sus up: (error: )?(the run was not real time: .*; )?\d+ steps in "
                     r"fail-safe \((\d+ )?the controller's(, \d+ while the plant itself was "
                     r"behind)?\)$", output, re.MULTILINE), output


# A second Ctrl-C kills the nodes; the recorder, passed it as its own second, closes its bag -

def test_a_second_ctrl_c_leaves_the_bag_closed(run, tmp_path):
    bag = tmp_path / 'bag'
    process = run(184, '--record', str(bag), '--road', 'bump')   # until stopped
    running_in_realtime(process)
    end = time.monotonic() + 60.0
    while not list(bag.glob('*.mcap')) and time.monotonic() < end:
        time.sleep(0.1)
    time.sleep(1.0)
    process.send_signal(signal.SIGINT)
    for line in process.stdout:
        if line == 'sus up: stopping\n':
            break
    process.send_signal(signal.SIGINT)
    output, _ = process.communicate(timeout=60)
    assert node_processes(184) == [] and node_processes(184, recorder=True) == []
    # The recorder was killed with the nodes: its bag had no summary, no metadata.yaml.
    assert (bag / 'metadata.yaml').is_file(), output
    assert 'left unclosed' not in output and 'recorder was killed' not in output, output


def test_a_stop_during_the_run_is_still_a_stop(run):
    process = run(184, '--road', 'bump')
    running_in_realtime(process)
    time.sleep(1.0)
    process.send_signal(signal.SIGINT)
    output, _ = process.communicate(timeout=60)
    assert ended_cleanly(process, output), output
    assert 'sus up: stopping' in output and 'stopped before' not in output, output
    assert 'ended during the run' not in output, output
    assert node_processes(184) == []


# sus up's own node hung as it closed ------------------------------------------------------

# The teardown seen once not to end (in Fast DDS, after sus up was starved of CPU for 9 s):
# it ended by its 4 s watchdog with a traceback of every thread and status 1, the run's
# verdict unsaid.
HUNG_TEARDOWN = '''
import sys, time
import sus.cli.up
sus.cli.up.Progress.close = lambda self: time.sleep(600)
from sus.cli.main import main
sys.exit(main(sys.argv[1:]))
'''


def test_sus_up_whose_node_hangs_as_it_closes_ends_with_the_runs_status_and_a_line():
    from sus.nodes.main import END_MARGIN_S

    started = time.monotonic()
    ended = subprocess.run(
        [sys.executable, '-c', HUNG_TEARDOWN, 'up', '--domain-id', '183', '--mode', 'lockstep',
         '--duration', '0.5', '--road', 'bump'],
        env=ros_environment(0), capture_output=True, text=True, timeout=120)
    output = ended.stdout + ended.stderr
    assert ended.returncode == 0, output
    assert output.endswith(f'sus up: its ROS node did not close within {END_MARGIN_S:g} s '
                           "(hung in the DDS library's teardown): ended without it\n"), output
    assert 'Traceback' not in output and 'Thread 0x' not in output, output
    assert time.monotonic() - started < 60.0
    assert node_processes(183) == []
