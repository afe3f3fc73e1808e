"""Truncated and corrupt bags: one clear error naming file and offset; repair recovers."""

import shutil

import pytest
import yaml
from mcap.reader import make_reader
from rosbags.highlevel import AnyReader
from rosbags.typesys import Stores, get_typestore

from sus.bag.errors import DamagedFile
from sus.bag.reader import Bag
from sus.bag.writer import BagWriter
from sus.cli.main import main

STORE = get_typestore(Stores.ROS2_JAZZY)
N_MESSAGES = 4000


def _header(i):
    header, time = STORE.types['std_msgs/msg/Header'], STORE.types['builtin_interfaces/msg/Time']
    return bytes(STORE.serialize_cdr(header(time(i // 1000, i % 1000 * 1_000_000), f'm{i}'),
                                     'std_msgs/msg/Header'))


@pytest.fixture
def killed_bag(tmp_path):
    """A bag as a killed recorder leaves it: chunks flushed every 0.5 s, no summary."""
    path = tmp_path / 'killed'
    writer = BagWriter(path, custom={'mode': 'test'})
    topic = writer.add_topic('/h', 'std_msgs/msg/Header')
    for i in range(N_MESSAGES):
        writer.write(topic, 10**18 + i * 1_000_000, _header(i))
    writer._stream.flush()  # what the OS holds when the process dies; no close()
    return path


def test_killed_bag_gives_one_line_with_file_and_offset(killed_bag, capsys):
    file = killed_bag / 'killed_0.mcap'
    with pytest.raises(DamagedFile) as error:
        list(Bag(killed_bag).messages())
    assert str(file) in str(error.value) and error.value.offset == file.stat().st_size
    assert main(['analyze', str(killed_bag)]) == 2
    err = capsys.readouterr().err
    assert err.count('\n') == 1 and str(file) in err and 'byte offset' in err


def test_killed_bag_is_readable_as_it_is(killed_bag):
    bag = Bag(killed_bag)
    data = [m.data for m in bag.messages(tolerate_damage=True)]
    # All but the last half second (the chunk still in memory) is on disk.
    assert N_MESSAGES - 501 <= len(data) < N_MESSAGES
    assert data == [_header(i) for i in range(len(data))]
    assert len(bag.damage) == 1


def test_repair_recovers_every_complete_message(killed_bag, capsys):
    before = [m.data for m in Bag(killed_bag).messages(tolerate_damage=True)]
    assert main(['bag', 'repair', str(killed_bag)]) == 0
    assert 'rewrote' in capsys.readouterr().out
    assert (killed_bag / 'metadata.yaml').is_file()
    bag = Bag(killed_bag)
    assert [m.data for m in bag.messages()] == before
    assert bag.information['message_count'] == len(before)
    assert bag.custom == {'mode': 'test'}
    with AnyReader([killed_bag], default_typestore=STORE) as reader:
        assert reader.message_count == len(before)
    with open(killed_bag / 'killed_0.mcap', 'rb') as stream:
        assert sum(1 for _ in make_reader(stream).iter_messages()) == len(before)
    # The file ends as rosbag2 ends one: with its metadata, in a `rosbag2` record.
    with open(killed_bag / 'killed_0.mcap', 'rb') as stream:
        records = {m.name: m.metadata for m in make_reader(stream).iter_metadata()}
    assert set(records) == {'sus', 'rosbag2'}
    information = yaml.safe_load(records['rosbag2']['serialized_metadata'])
    assert information['message_count'] == len(before)
    assert [f['path'] for f in information['files']] == ['killed_0.mcap']


@pytest.mark.parametrize('cut', [0.3, 0.71])
def test_truncated_file_names_the_cut(tmp_path, cut):
    path = tmp_path / 'cut'
    with BagWriter(path) as writer:
        topic = writer.add_topic('/h', 'std_msgs/msg/Header')
        for i in range(N_MESSAGES):
            writer.write(topic, i * 1_000_000, _header(i))
    file = path / 'cut_0.mcap'
    data = file.read_bytes()
    file.write_bytes(data[:int(len(data) * cut)])
    with pytest.raises(DamagedFile) as error:
        list(Bag(path).messages())
    assert 0 < error.value.offset <= len(data) * cut
    assert f'{file}: truncated record' in str(error.value)
    repaired = shutil.copytree(path, tmp_path / 'repaired')
    assert main(['bag', 'repair', str(repaired)]) == 0
    recovered = [m.data for m in Bag(repaired).messages()]
    assert recovered == [_header(i) for i in range(len(recovered))]
    assert len(recovered) >= N_MESSAGES * cut - 600


def test_corrupt_chunk_fails_its_crc(tmp_path, capsys):
    path = tmp_path / 'corrupt'
    with BagWriter(path, compression=False) as writer:
        topic = writer.add_topic('/h', 'std_msgs/msg/Header')
        for i in range(N_MESSAGES):
            writer.write(topic, i * 1_000_000, _header(i))
    file = path / 'corrupt_0.mcap'
    data = bytearray(file.read_bytes())
    data[len(data) // 2] ^= 0xFF
    file.write_bytes(bytes(data))
    assert main(['bag', 'info', str(path)]) == 1
    out = capsys.readouterr().out
    assert 'chunk fails its CRC at byte offset' in out and str(file) in out


def test_a_failed_repair_leaves_the_original_and_a_retry_never_replaces_it(
        killed_bag, monkeypatch, capsys):
    import sus.bag.repair as repair

    original = (killed_bag / 'killed_0.mcap').read_bytes()
    real_rewrite = repair._rewrite

    def disk_full(contents, path, name):
        with open(path, 'wb') as stream:
            stream.write(b'\x89MCAP')   # what a full disk leaves
        raise OSError(28, 'No space left on device')

    monkeypatch.setattr(repair, '_rewrite', disk_full)
    for _ in range(2):   # the retry, on the same full disk
        assert main(['bag', 'repair', str(killed_bag)]) == 2
        err = capsys.readouterr().err
        assert 'No space left on device' in err and 'original is left as it was' in err
        assert (killed_bag / 'killed_0.mcap').read_bytes() == original
        assert sorted(p.name for p in killed_bag.iterdir()) == ['killed_0.mcap']

    monkeypatch.setattr(repair, '_rewrite', real_rewrite)
    assert main(['bag', 'repair', str(killed_bag)]) == 0
    assert (killed_bag / 'killed_0.mcap.damaged').read_bytes() == original
    # The repaired file is complete now; were it damaged again, the kept original stays.
    (killed_bag / 'killed_0.mcap').write_bytes(b'junk')
    assert main(['bag', 'repair', str(killed_bag)]) == 2
    assert 'already kept' in capsys.readouterr().err
    assert (killed_bag / 'killed_0.mcap.damaged').read_bytes() == original


def test_playing_a_file_without_messages_fails(tmp_path):
    import subprocess
    import sys

    from node_processes import ros_environment

    from sus.bag.writer import BagWriter

    empty = tmp_path / 'empty'
    with BagWriter(empty) as writer:   # a whole bag, a topic, no message
        writer.add_topic('/h', 'std_msgs/msg/Header')
    result = subprocess.run([sys.executable, '-m', 'sus.cli.main', 'play', str(empty)],
                            env=ros_environment(190), capture_output=True, text=True,
                            timeout=60)
    assert result.returncode == 1, result.stderr
    assert result.stderr.splitlines()[-1] == f'sus play: error: {empty}: no message to play'
