"""A run recorded by sus up --record: complete, analysable, replayable and playable."""

import os
import re
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
from node_processes import node_processes, ros_environment
from test_nodes_up import ended_cleanly

from sus.bag.analyze import read_recording, run_model
from sus.bag.published import compare
from sus.bag.reader import Bag
from sus.config import load_law, load_model, load_road
from sus.processes import RECORDED_TOPICS
from sus.simulation import simulate
from sus.topics import (
    APPLIED_TOPIC,
    CLOCK_TOPIC,
    COMMAND_TOPIC,
    CONTROLLER_STATUS,
    DIAGNOSTICS_TOPIC,
    LOOP_STATUS,
    ROAD_TOPIC,
    SUSPENSION_TOPIC,
    resolved,
)

DURATION_S = 2.0
LAW = 'continuous_skyhook'


def sus(domain_id, *words, timeout=180):
    return subprocess.run([sys.executable, '-m', 'sus.cli.main', *words],
                          env=ros_environment(domain_id), capture_output=True, text=True,
                          timeout=timeout)


@pytest.fixture(scope='module')
def bag(tmp_path_factory):
    path = tmp_path_factory.mktemp('up') / 'run'
    result = sus(160, 'up', '--road', 'step', '--controller', LAW, '--mode', 'lockstep',
                 '--duration', str(DURATION_S), '--record', str(path), '--quiet')
    assert result.returncode == 0, result.stdout + result.stderr
    return path


def test_lockstep_recording_is_complete_and_equals_simulate(bag):
    recorded = Bag(bag)
    assert recorded.custom['mode'] == 'lockstep' and recorded.custom['law'] == LAW
    recording = read_recording(recorded, run_model(recorded))
    n = round(DURATION_S * 1000) + 1
    assert recording.run.time_s.size == n and recording.dropped_samples == 0
    assert list(recording.segments) == ['/controller']
    model, options = load_model()
    run = simulate(model, load_law(LAW, model.damper),
                   load_road('step', model.vehicle.axle_positions_m), DURATION_S, **options)
    for name, values in run.outputs.items():
        np.testing.assert_allclose(recording.run[name], values, rtol=0, atol=1e-9, err_msg=name)
    np.testing.assert_array_equal(recording.run.current_A[:-1], run.current_A[:-1])


def test_the_bag_holds_every_message_each_node_published(bag):
    counts = {count.topic: count for count in compare(Bag(bag))}
    # Every topic of the contract, reported by the node that publishes it.
    assert set(counts) == {topic.split(':')[0] for topic in RECORDED_TOPICS}
    n = round(DURATION_S * 1000)
    # One state per step from 0 to n, state 0 also during the handshake; damper/applied
    # once per step; a command per state answered, the answer to state 0 again if the plant
    # asked again long after it (docs/topics.md).
    assert counts[resolved(SUSPENSION_TOPIC)].published >= n + 1
    assert counts[resolved(APPLIED_TOPIC)].published == n
    assert n + 1 <= counts[resolved(COMMAND_TOPIC)].published <= n + 3
    assert counts[resolved(ROAD_TOPIC)].published >= n + 1
    for topic, count in counts.items():
        assert count.recorded == count.published, topic


def test_the_bag_says_what_the_publishers_offered(bag):
    import yaml
    # The recorder subscribed before any node published: the metadata has, as rosbag2
    # writes them, the profiles the graph gives of each publisher (DDS does not tell their
    # history and depth), not the recorder's own request (keep last 100 000).
    information = yaml.safe_load((bag / 'metadata.yaml').read_text())
    offered = {entry['topic_metadata']['name']: entry['topic_metadata']['offered_qos_profiles']
               for entry in information['rosbag2_bagfile_information']['topics_with_message_count']}
    assert [(p['history'], p['depth'], p['reliability'], p['durability'])
            for p in offered[resolved(ROAD_TOPIC)]] == [('unknown', 0, 'reliable', 'volatile')]
    # road, plant, controller and the recorder, as the recorder saw them at its looks at
    # the graph, once a second: in a run this short (about 3 s from start to end) one may
    # join after its last look (seen once in about 10 parallel suites), and in 2 of about 8
    # suite runs the graph gave a fifth profile, with no fifth node's status in the bag
    # (neither root-caused).
    diagnostics = offered[DIAGNOSTICS_TOPIC]
    assert len(diagnostics) in (3, 4, 5)
    assert {(p['reliability'], p['durability']) for p in diagnostics} == {('reliable', 'volatile')}


def test_replay_test_passes_for_the_recorded_law_and_fails_for_another(bag):
    same = sus(161, 'replay-test', str(bag), '--controller', LAW)
    assert same.returncode == 0, same.stdout + same.stderr
    assert f'{round(DURATION_S * 1000)} samples compared, 0 unanswered' in same.stdout
    other = sus(161, 'replay-test', str(bag), '--controller', 'passive')
    assert other.returncode != 0
    assert 'FAILED: max current difference' in other.stdout + other.stderr


def test_play_republishes_the_recorded_messages(bag):
    import rclpy
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from sensor_msgs.msg import JointState

    recorded = {message.log_time_ns: message.data for message in Bag(bag).messages(
        [resolved(SUSPENSION_TOPIC)])}
    by_content = set(recorded.values())
    context = rclpy.Context()
    rclpy.init(context=context, domain_id=162)
    node = rclpy.create_node('play_probe', context=context)
    received = []
    node.create_subscription(JointState, SUSPENSION_TOPIC, received.append,
                             QoSProfile(depth=10000, reliability=ReliabilityPolicy.RELIABLE),
                             raw=True)
    player = subprocess.Popen([sys.executable, '-m', 'sus.cli.main', 'play', str(bag),
                               '--topics', resolved(SUSPENSION_TOPIC), '--delay', '3'],
                              env=ros_environment(162),
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        from rclpy.executors import SingleThreadedExecutor
        executor = SingleThreadedExecutor(context=context)
        executor.add_node(node)
        deadline = time.monotonic() + 60
        while player.poll() is None and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.05)
        # What the player sent before it ended waits in the reader: a spin takes one.
        end = time.monotonic() + 10
        while len(received) < len(recorded) and time.monotonic() < end:
            executor.spin_once(timeout_sec=0.05)
        assert player.wait(10) == 0
    finally:
        if player.poll() is None:
            player.kill()
            player.wait()
        node.destroy_node()
        rclpy.try_shutdown(context=context)
    # Discovered during the delay: every message arrives, byte for byte.
    assert len(received) == len(recorded)
    assert all(bytes(message) in by_content for message in received)


def test_a_run_on_sensors_records_the_sensors_and_their_parameters(tmp_path):
    from sus.config import load_estimator, load_sensors
    from sus.processes import RECORDED_SENSOR_TOPICS
    from sus.simulation import simulate_on_sensors

    duration_s = 1.0
    path = tmp_path / 'sensors'
    result = sus(163, 'up', '--road', 'pitch_mode', '--controller', LAW, '--mode',
                 'lockstep', '--measurement', 'sensors', '--duration', str(duration_s),
                 '--record', str(path), '--quiet')
    assert result.returncode == 0, result.stdout + result.stderr
    recorded = Bag(path)
    assert recorded.custom['measurement'] == 'sensors'
    assert recorded.custom['sensors']['sensors.corner_accelerometer.rate_hz'] > 0
    counts = {count.topic: count for count in compare(recorded)}
    for topic in RECORDED_SENSOR_TOPICS:
        name = topic.split(':')[0]
        assert counts[name].published >= round(duration_s * 1000) + 1, name
        assert counts[name].recorded == counts[name].published, name
    # The controller answered its estimates: the commands of the offline run on sensors.
    model, options = load_model()
    run = simulate_on_sensors(model, load_law(LAW, model.damper),
                              load_road('pitch_mode', model.vehicle.axle_positions_m),
                              duration_s, load_sensors(1.0 / options['step_s']),
                              load_estimator(options['step_s']), **options)
    recording = read_recording(recorded, run_model(recorded))
    np.testing.assert_array_equal(recording.run.current_A[:-1], run.current_A[:-1])


# The views a user opens at once (config/foxglove, config/plotjuggler) ------------------

ROTATION = {'roll', 'pitch', 'yaw'}   # what either tool adds beside a quaternion


def resolves(message, segments):
    """Whether ``segments`` (field names, ``name[i]``, ``@rpy``) name a number, a string or
    a quaternion's roll / pitch / yaw in ``message``."""
    value = message
    for i, segment in enumerate(segments):
        if segment == '@rpy' or (segment in ROTATION and i == len(segments) - 1
                                 and hasattr(value, 'w')):
            if not all(hasattr(value, axis) for axis in 'xyzw'):
                return False
            if segment == '@rpy':
                return segments[i + 1:] in ([axis] for axis in ROTATION)
            return True
        field, _, index = segment.partition('[')
        if not hasattr(value, field):
            return False
        value = getattr(value, field)
        if index:
            if int(index.rstrip(']')) >= len(value):
                return False
            value = value[int(index.rstrip(']'))]
    return isinstance(value, (int, float, str, np.number))


def newest(bag):
    return {message.topic: decoded for message, decoded in Bag(bag).decoded()}


def test_every_path_of_the_foxglove_layout_is_in_a_recorded_bag(bag):
    import json

    from sus.config import config_dir

    messages = newest(bag)
    layout = json.loads((config_dir() / 'foxglove' / 'sus.json').read_text())
    paths = [path['value'] for panel in layout['configById'].values()
             for path in panel.get('paths', [])]
    topics = [panel['topicToRender'] for panel in layout['configById'].values()
              if 'topicToRender' in panel]
    assert len(paths) >= 26 and topics
    for path in paths:
        topic, *segments = path.split('.')
        assert topic in messages and resolves(messages[topic], segments), path
    assert set(topics) <= set(messages)
    # The diagnostics panels show statuses the plant publishes, by name and hardware id.
    panels = [p for p in layout['configById'].values() if 'selectedName' in p]
    assert {p['selectedName'] for p in panels} == {LOOP_STATUS, CONTROLLER_STATUS}
    published = {(status.hardware_id, status.name)
                 for _, diagnostics in Bag(bag).decoded([DIAGNOSTICS_TOPIC])
                 for status in diagnostics.status}
    assert all((p['selectedHardwareId'], p['selectedName']) in published for p in panels)


def test_every_curve_of_the_plotjuggler_layout_is_in_a_recorded_bag(bag):
    import xml.etree.ElementTree as ElementTree

    from sus.config import config_dir

    messages = newest(bag)
    curves = [curve.get('name') for curve in ElementTree.parse(
        config_dir() / 'plotjuggler' / 'sus.xml').iter('curve')]
    assert len(curves) >= 35
    for curve in curves:
        topic = max((t for t in messages if curve.startswith(t + '/')), key=len, default=None)
        assert topic is not None, curve
        segments = curve[len(topic) + 1:].split('/')
        message = messages[topic]
        if hasattr(message, 'name') and segments[0] in list(message.name):
            # A JointState: its series are /topic/<joint>/<field>.
            joint, field = segments
            assert len(getattr(message, field)) == len(message.name), curve
        else:
            assert resolves(message, segments), curve


# sus up's line when it was not listening (sus.cli.up), and the lease past which Fast DDS's
# writers forget a reader (config/fastdds.xml) [s].
STARVED = re.compile(r'while sus up was not listening \(for (\d+) s')
LEASE_S = 5


@pytest.mark.alone
def test_a_recorder_stopped_for_a_while_loses_nothing_of_a_real_time_run(tmp_path):
    """The recorder stopped (SIGSTOP) for 0.3 s of a real-time run, long enough to fill its
    shared-memory queue: the samples dropped meanwhile are sent again once it asks, every
    topic whole. With the states and /clock kept 1 deep, some 250 of each were lost."""
    path = tmp_path / 'run'
    up = subprocess.Popen([sys.executable, '-m', 'sus.cli.main', 'up', '--mode', 'realtime',
                           '--duration', '6', '--record', str(path)],
                          env=ros_environment(164), stdout=subprocess.PIPE,
                          stderr=subprocess.STDOUT, text=True)
    try:
        for line in up.stdout:
            if 'running in realtime mode' in line:
                break
        (recorder,) = node_processes(164, recorder=True)
        time.sleep(1.0)
        os.kill(recorder, signal.SIGSTOP)
        time.sleep(0.3)
        os.kill(recorder, signal.SIGCONT)
        output = up.communicate(timeout=120)[0]
    finally:
        if up.poll() is None:   # stopped as Ctrl-C stops it, its nodes with it
            up.send_signal(signal.SIGINT)
            up.wait(timeout=60)
    starved = STARVED.search(output)
    if starved and int(starved.group(1)) >= LEASE_S:
        # The machine starved the run past the lease (seen in CI beside another file's run:
        # a 2.7 s stall, sus up not listening for 6 s): the writers forgot their readers
        # meanwhile, and what the bag lacks is to be said, not that it lacks nothing.
        assert up.returncode == 1 and f'{path} lacks ' in output, output
        return
    # Exit 1 only for a run the machine did not keep in real time (a few missed steps under
    # load), which says nothing of what the bag holds.
    assert ended_cleanly(up, output), output
    counts = compare(Bag(path))
    assert {resolved(SUSPENSION_TOPIC), resolved(CLOCK_TOPIC)} <= {c.topic for c in counts}
    assert [(c.topic, c.lost) for c in counts if c.lost] == [], output


# What a bag lacks: one check, sus up --record's end and sus bag info alike ---------------

RUN = {'run_id': '20261224T000000-0a1b2c'}


def reported_bag(path, published, recorded, unreported=0, custom=None, report=True,
                 forged_by=None):
    """A bag of ``recorded`` headers on /h, of which the road reported ``published`` (a
    count, or one per report of the road's; no report if not ``report``), and ``unreported``
    on /u, which no node reported; ``forged_by``: the recorder's status says the road's first
    report was written by that node."""
    from rosbags.typesys import Stores, get_typestore

    from sus.bag.published import REPORTS, forged_values
    from sus.bag.writer import BagWriter
    from sus.topics import PUBLISHED, status_name

    store = get_typestore(Stores.ROS2_JAZZY)
    types = store.types
    stamp, header = types['builtin_interfaces/msg/Time'], types['std_msgs/msg/Header']
    pair = types['diagnostic_msgs/msg/KeyValue']

    def diagnostics(name, values):
        return bytes(store.serialize_cdr(types['diagnostic_msgs/msg/DiagnosticArray'](
            header(stamp(0, 0), ''), [types['diagnostic_msgs/msg/DiagnosticStatus'](
                0, name, '', '', [pair(*value) for value in values])]),
            'diagnostic_msgs/msg/DiagnosticArray'))

    with BagWriter(path, custom=custom) as writer:
        for topic, count in (('/h', recorded), ('/u', unreported)):
            handle = writer.add_topic(topic, 'std_msgs/msg/Header')
            for i in range(count):
                writer.write(handle, i + 1, bytes(store.serialize_cdr(
                    header(stamp(0, i), ''), 'std_msgs/msg/Header')))
        if report:
            handle = writer.add_topic(DIAGNOSTICS_TOPIC, 'diagnostic_msgs/msg/DiagnosticArray')
            counts = published if isinstance(published, tuple) else (published,)
            for i, count in enumerate(counts):
                writer.write(handle, recorded + 1 + i, diagnostics(
                    status_name('road', PUBLISHED), [('/h', str(count)),
                                                     (DIAGNOSTICS_TOPIC, '1')]))
            if forged_by:
                writer.write(handle, recorded + 1 + len(counts), diagnostics(
                    status_name('recorder', REPORTS), forged_values(
                        [(status_name('road', PUBLISHED), recorded + 1, forged_by)])))
    return path


def bag_info(path, capsys):
    """(exit status, output lines) of sus bag info ``path``."""
    from sus.cli.main import main

    return main(['bag', 'info', str(path)]), capsys.readouterr().out.splitlines()


@pytest.mark.parametrize('name, bag_args, lacks', [
    ('whole', (10, 10), ''),
    ('short', (10, 7), '{bag} lacks 3 of the 11 messages the nodes published (/h 3): '
                       'sus bag info'),
    # A publisher that sent no report wrote on /h too (a bystander republishing the run's
    # samples, changed): which messages are the nodes' is not known.
    ('more', (7, 10), '{bag}: it holds 3 messages more than the nodes reported publishing '
                      '(/h 10 of 7), from a publisher that sent no report: sus bag info'),
    # A run's bag (run_id): every node of it reports, so a topic none did is one whose
    # node was killed or whose report was lost, what it lacks not known.
    ('unreported in a run', (10, 10, 3, RUN), '{bag} holds /u, which no node reported '
                                              'publishing: what it lacks of them is not '
                                              'known: sus bag info'),
    ('short and unreported in a run', (10, 8, 3, RUN),
     '{bag} lacks 2 of the 11 messages the nodes published (/h 2); {bag} holds /u, which no '
     'node reported publishing: what it lacks of them is not known: sus bag info'),
    # sus record of publishers of one's own: anyone may have published /u.
    ('unreported, no run', (10, 10, 3), ''),
    ('no report in a run', (0, 10, 3, RUN, False),
     "{bag} holds no node's report of what it published: what it lacks is not known"),
    ('no report, no run', (0, 10, 3, None, False), ''),
    # Anyone may publish a report under the road's name: two different ones are a second
    # publisher under its name, whichever came first (the newest was believed: a false
    # alarm, or the fake one ignored without a word).
    ('a second report', ((10, 999999), 10, 0, RUN),
     '{bag}: 2 different reports of what road published (/h 10 and 999999): a second '
     'publisher under its name; taken as no report: sus bag info'),
    ('a report before its own', ((999999, 10), 10, 0, RUN),
     '{bag}: 2 different reports of what road published (/h 999999 and 10): a second '
     'publisher under its name; taken as no report: sus bag info'),
    ('the same report twice', ((10, 10), 10), ''),
    # The recorder saw another node write it: a killed road's report, made up.
    ('a report another node wrote', (10, 10, 0, RUN, True, '/intruder'),
     '{bag}: a report of what road published was written by /intruder, not by road; taken '
     'as no report: sus bag info'),
])
def test_sus_up_and_bag_info_find_the_same_bag_lacking(tmp_path, capsys, name, bag_args,
                                                       lacks):
    from sus.cli.up import losses

    path = reported_bag(tmp_path / name.replace(' ', '_'), *bag_args)
    assert losses(path) == lacks.format(bag=path)
    status, lines = bag_info(path, capsys)
    assert status == (1 if lacks else 0), lines


def test_bag_info_says_which_report_it_does_not_believe_and_lists_its_topics(tmp_path,
                                                                             capsys):
    status, lines = bag_info(reported_bag(tmp_path / 'run', (10, 999999), 10, 0, RUN), capsys)
    assert status == 1
    assert 'not believed, taken as no report: 2 different reports of what road published ' \
           '(/h 10 and 999999): a second publisher under its name' in lines
    assert '  /h                                     ?        10  no node reported it' in lines


def test_bag_info_lists_what_no_node_reported_with_what_was_recorded(tmp_path, capsys):
    status, lines = bag_info(reported_bag(tmp_path / 'run', 10, 8, 3, RUN), capsys)
    assert status == 1
    assert '  /h                                    10         8  lost 2' in lines
    assert '  /u                                     ?         3  no node reported it' in lines


@pytest.mark.parametrize('check', ['compare', 'bag info'])
def test_the_check_reads_the_bag_once(tmp_path, monkeypatch, capsys, check):
    # Twice (the reports on /diagnostics, then the counts) took 3.1 s of CPU time for a
    # minute of a recorded run; once, 1.7 s.
    path = reported_bag(tmp_path / 'bag', 10, 8, 3, RUN)
    reads = []
    messages = Bag.messages

    def counted(self, *args, **kwargs):
        reads.append(args)
        return messages(self, *args, **kwargs)

    monkeypatch.setattr(Bag, 'messages', counted)
    if check == 'compare':
        assert [(c.topic, c.published, c.recorded) for c in compare(Bag(path))] == [
            (DIAGNOSTICS_TOPIC, 1, 1), ('/h', 10, 8)]
    else:
        status, lines = bag_info(path, capsys)
        assert status == 1
        assert '  /h                                    10         8  lost 2' in lines
    assert len(reads) == 1
