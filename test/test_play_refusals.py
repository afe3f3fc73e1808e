"""What sus play refuses before it plays, in one line (exit 2): a file that is no bag, a bag
of types not installed, a ROS domain another run is on; and a damaged bag, played as far as
it reads, exits 1 saying how much."""

import os
import subprocess
import sys

import pytest
from node_processes import ros_environment

from sus import domain
from sus.bag.reader import Bag
from sus.bag.writer import BagWriter
from sus.cli.main import main
from sus.domain import claimed

#: The domain of the tests that start ROS.
DOMAIN_ID = 202
#: The domain the tests of the claim name: refused before ROS starts.
CLAIMED_DOMAIN_ID = 203
WEIRD = 'my_pkg/msg/Weird'


def _int32(value):
    return b'\x00\x01\x00\x00' + value.to_bytes(4, 'little')


def _bag(path, n):
    """A bag folder of ``n`` std_msgs/msg/Int32 on /count, 1 ms apart."""
    with BagWriter(path) as writer:
        handle = writer.add_topic('/count', 'std_msgs/msg/Int32')
        for k in range(n):
            writer.write(handle, k * 1_000_000 + 1, _int32(k))
    return path


def _foreign_mcap(path, topics):
    """An MCAP file of the ros2 profile, one message on each of ``topics`` ({topic: type})."""
    from mcap.writer import Writer

    with open(path, 'wb') as stream:
        writer = Writer(stream)
        writer.start(profile='ros2', library='test')
        for k, (topic, type_name) in enumerate(topics.items()):
            schema = writer.register_schema(type_name, 'ros2msg', b'int32 data')
            channel = writer.register_channel(topic, 'cdr', schema)
            writer.add_message(channel, log_time=k + 1, publish_time=k + 1, data=_int32(k))
        writer.finish()
    return path


def _play(*words):
    return subprocess.run([sys.executable, '-m', 'sus.cli.main', 'play', *map(str, words)],
                          env=ros_environment(DOMAIN_ID), capture_output=True, text=True,
                          timeout=60)


@pytest.fixture(autouse=True)
def ros_domain(monkeypatch):
    """A domain of these tests' own for any player that starts in this process."""
    monkeypatch.setenv('ROS_DOMAIN_ID', str(CLAIMED_DOMAIN_ID))
    monkeypatch.setenv('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')


@pytest.mark.parametrize('name, content', [
    ('empty.mcap', b''),
    ('random.mcap', bytes(range(256)) * 20),
    ('text.txt', b'hello\n'),
    ('foreign.db3', b'SQLite format 3\x00' + bytes(200)),
    ('folder/folder_0.mcap', b'not a bag' * 100),
])
def test_a_file_that_is_no_mcap_at_all_is_refused_in_one_line(capsys, tmp_path, name,
                                                               content):
    # Nothing in it to repair: no advice to.
    path = tmp_path / name
    path.parent.mkdir(exist_ok=True)
    path.write_bytes(content)
    assert main(['play', str(path.parent if name.startswith('folder/') else path)]) == 2
    assert capsys.readouterr().err == f'sus play: error: {path}: not an MCAP file\n'


def test_a_device_is_no_bag(capsys):
    assert main(['play', '/dev/null']) == 2
    assert capsys.readouterr().err == \
        'sus play: error: /dev/null: not a bag (a folder or an .mcap file)\n'


def test_a_damaged_bag_plays_what_it_reads_and_exits_1_saying_how_much(tmp_path):
    whole = _bag(tmp_path / 'whole', 3000) / 'whole_0.mcap'
    cut = tmp_path / 'cut.mcap'
    cut.write_bytes(whole.read_bytes()[:whole.stat().st_size // 2])
    readable = sum(1 for _ in Bag(cut).messages(tolerate_damage=True))
    assert 0 < readable < 3000
    result = _play(cut, '--rate', '20')
    assert result.returncode == 1, result.stderr
    assert result.stdout.splitlines() == [
        f'published {readable} messages, those before the damage']
    assert f'sus play: error: {cut}: ' in result.stderr and 'sus bag repair' in result.stderr


def test_a_topic_of_a_type_not_installed_is_skipped_with_a_warning(tmp_path):
    bag = _foreign_mcap(tmp_path / 'foreign.mcap', {'/weird': WEIRD,
                                                    '/count': 'std_msgs/msg/Int32'})
    result = _play(bag)
    assert result.returncode == 0, result.stderr
    assert result.stdout.splitlines() == ['published 1 messages']
    assert result.stderr.splitlines() == [
        f"sus play: warning: /weird: message type {WEIRD} is not installed (No module named "
        f"'my_pkg'); its messages were not played"]


def test_a_bag_of_types_not_installed_only_is_refused_in_one_line(tmp_path):
    bag = _foreign_mcap(tmp_path / 'foreign.mcap', {'/weird': WEIRD})
    result = _play(bag)
    assert result.returncode == 2, result.stderr
    assert result.stderr.splitlines() == [
        f"sus play: error: {bag}: no message to play: /weird: message type {WEIRD} is not "
        f"installed (No module named 'my_pkg')"]


@pytest.mark.parametrize('named_by', ['--domain-id', 'ROS_DOMAIN_ID'])
def test_a_domain_another_run_holds_is_refused_before_playing(capsys, monkeypatch, tmp_path,
                                                              named_by):
    monkeypatch.setattr(domain, 'LOCK_FOLDER', tmp_path / 'sus-ros-domains')
    bag = _bag(tmp_path / 'bag', 10)
    flag = ['--domain-id', str(CLAIMED_DOMAIN_ID)] if named_by == '--domain-id' else []
    with claimed(CLAIMED_DOMAIN_ID, 1, 'sus up'):
        assert main(['play', str(bag), *flag]) == 2
    assert capsys.readouterr().err == (
        f'sus play: error: ROS domain {CLAIMED_DOMAIN_ID} is taken on this host by sus up '
        f'(pid {os.getpid()}): give this run a domain of its own, or stop that one\n')


def test_a_domain_where_a_plant_publishes_is_refused(tmp_path):
    import rclpy
    from sensor_msgs.msg import JointState

    from sus.topics import SUSPENSION_TOPIC

    bag = _bag(tmp_path / 'bag', 10)
    context = rclpy.Context()
    rclpy.init(context=context, domain_id=DOMAIN_ID)
    try:
        node = rclpy.create_node('plant', context=context)
        node.create_publisher(JointState, SUSPENSION_TOPIC, 1)
        result = _play(bag)
        node.destroy_node()
    finally:
        rclpy.try_shutdown(context=context)
    assert result.returncode == 2, result.stderr
    assert result.stderr.splitlines() == [
        f'sus play: error: ROS domain {DOMAIN_ID} has a run on it already ({SUSPENSION_TOPIC} '
        f'is published by /plant): give sus play a --domain-id of its own, or stop that run']
    assert result.stdout == ''


def test_a_bag_of_a_free_domain_plays_whole(tmp_path):
    result = _play(_bag(tmp_path / 'bag', 100), '--domain-id', DOMAIN_ID)
    assert result.returncode == 0, result.stderr
    assert result.stdout.splitlines() == ['published 100 messages']
