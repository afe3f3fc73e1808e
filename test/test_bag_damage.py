"""Truncated and corrupt bags: one clear error naming file and offset; repair recovers."""

import shutil

import pytest
import yaml
from mcap.reader import make_reader
from rosbags.highlevel import AnyReader
from rosbags.typesys import Stores, get_typestore
from test_bag_defects import HEADER, OFFERED, _headers_bag, _one_line_error, _records

from sus.bag import metadata
from sus.bag.errors import DamagedFile, OtherRunFile
from sus.bag.reader import Bag, differences
from sus.bag.writer import BagWriter
from sus.cli.main import main

STORE = get_typestore(Stores.ROS2_JAZZY)
STRING = 'std_msgs/msg/String'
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
    repaired = killed_bag / 'killed_0.mcap'
    repaired.write_bytes(repaired.read_bytes()[:len(original) // 2])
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


# -- a channel defined in a damaged chunk; a file of another run --------------------------


def _flip_chunk(file, index):
    """Flip a byte in the body of the ``index``-th chunk of ``file``, which then fails its
    CRC; returns the chunk's offset."""
    offset, _, length = [r for r in _records(file) if r[1] == 0x06][index]
    data = bytearray(file.read_bytes())
    data[offset + 9 + length // 2] ^= 0x10
    file.write_bytes(bytes(data))
    return offset


def test_repair_takes_a_channel_lost_with_its_chunk_from_the_summary(tmp_path, capsys):
    path = _headers_bag(tmp_path / 'first', 2000, flush_period_s=0.1)
    offset = _flip_chunk(path / 'first_0.mcap', 0)   # the one chunk with /h's channel
    assert main(['bag', 'repair', str(path)]) == 0
    out = capsys.readouterr().out
    # The first chunk closes at the message 0.1 s after the first: 101 messages.
    assert f'chunk fails its CRC at byte offset {offset}' in out
    assert 'rewrote 1899 complete messages, dropped 101 messages' in out
    bag = Bag(path)
    assert [m.data for m in bag.messages()] == [_header(i) for i in range(101, 2000)]
    assert bag.topics == {'/h': HEADER} and bag.information['message_count'] == 1899
    assert [t['topic_metadata']['offered_qos_profiles']
            for t in bag.information['topics_with_message_count']] == [OFFERED]


def test_repair_skips_and_counts_the_messages_of_a_channel_defined_nowhere(tmp_path, capsys):
    """A killed recorder leaves no summary: /a's channel and schema, in the first chunk
    only, are lost with it; /b's, of another type first used in a later chunk, are not."""
    path = tmp_path / 'nowhere'
    writer = BagWriter(path, custom={'mode': 'test'}, flush_period_s=0.1)
    a, b = writer.add_topic('/a', HEADER), writer.add_topic('/b', STRING)
    for i in range(2000):
        writer.write(a, 10**18 + i * 1_000_000, _header(i))
        if i >= 1000:
            writer.write(b, 10**18 + i * 1_000_000, bytes(STORE.serialize_cdr(
                STORE.types[STRING](data=f's{i}'), STRING)))
    writer._stream.flush()
    file = path / 'nowhere_0.mcap'
    before = [(m.topic, m.data) for m in Bag(path).messages(tolerate_damage=True)]
    on_b = [data for topic, data in before if topic == '/b']
    skipped = len(before) - len(on_b) - 101   # /a's, but for the first chunk's 101
    assert len(on_b) > 800 and skipped > 1700
    offset = _flip_chunk(file, 0)
    second = [r for r in _records(file) if r[1] == 0x06][1][0]
    assert main(['bag', 'repair', str(path)]) == 0
    line = capsys.readouterr().out.splitlines()[0]
    assert line.startswith(f'nowhere_0.mcap: chunk fails its CRC at byte offset {offset}')
    assert f'{skipped} messages on channel 1 skipped, no readable record of the file ' \
           f'defining it, the first at byte offset {second}; rewrote {len(on_b)} ' in line
    bag = Bag(path)
    assert [m.data for m in bag.messages()] == on_b and bag.topics == {'/b': STRING}
    assert [(t['topic_metadata']['name'], t['message_count'])
            for t in bag.information['topics_with_message_count']] == [('/b', len(on_b))]


def _recording(path, custom, n, close=True, start_ns=10**18, **options):
    writer = BagWriter(path, custom=custom, **options)
    topic = writer.add_topic('/h', HEADER)
    for i in range(n):
        writer.write(topic, start_ns + i * 1_000_000, _header(i))
    if close:
        writer.close()
    else:
        writer._stream.flush()
    return path


VEHICLE = {'vehicle.sprung_mass_kg': 21000.0}


OTHER_RUNS = pytest.mark.parametrize('ours, theirs, name, differs', [
    # sus up's runs: another run_id; a file named to sort after the bag's, metadata.yaml
    # listing those before the killed one.
    ({'run_id': 'a1', 'vehicle': VEHICLE}, {'run_id': 'b2', 'vehicle': VEHICLE},
     'other_0.mcap', "differing in run_id b2 (the bag's: a1)):"),
    # sus record's, without run ids: another vehicle; no metadata.yaml yet (killed before
    # the first split), the stranger's file sorting first.
    ({'mode': 'record', 'vehicle': VEHICLE},
     {'mode': 'record', 'vehicle': {'vehicle.sprung_mass_kg': 30000.0}}, 'a_0.mcap',
     'differing in vehicle)'),
])


def _with_stranger(tmp_path, ours, theirs, name):
    """A killed recording of ``ours`` (split every 0.5 s where it has a run_id), and the
    whole 300-message bag file of run ``theirs`` copied into its folder as ``name``."""
    split = 'run_id' in ours
    path = _recording(tmp_path / 'bag', ours, 2000, close=False,
                      max_duration_s=0.5 if split else None)
    (path / name).write_bytes((_recording(tmp_path / 'other', theirs, 300) / 'other_0.mcap')
                              .read_bytes())
    return path


@OTHER_RUNS
def test_repair_refuses_a_file_of_another_run(tmp_path, capsys, ours, theirs, name, differs):
    split = 'run_id' in ours
    path = _with_stranger(tmp_path, ours, theirs, name)
    stranger = path / name
    before = {p.name: p.read_bytes() for p in path.iterdir()}
    assert ('metadata.yaml' in before) == split
    assert main(['bag', 'repair', str(path)]) == 2
    _one_line_error(capsys, stranger, differs, 'not taken in')
    assert {p.name: p.read_bytes() for p in path.iterdir()} == before
    stranger.unlink()   # moved away, the bag is repaired
    assert main(['bag', 'repair', str(path)]) == 0
    bag = Bag(path)
    assert name not in bag.information['relative_file_paths'] and bag.custom == ours
    data = [m.data for m in bag.messages()]
    assert len(data) > 1400 and data == [_header(i) for i in range(len(data))]


@OTHER_RUNS
def test_the_reader_refuses_a_file_of_another_run(tmp_path, capsys, ours, theirs, name,
                                                  differs):
    """Not read after the bag's own (its 300 messages were, damage tolerated): the bag is
    refused, naming the file and what differs as repair does, repair not said to take it in."""
    path = _with_stranger(tmp_path, ours, theirs, name)
    stranger = path / name
    with pytest.raises(OtherRunFile) as error:
        Bag(path)
    assert str(error.value) == (f'{stranger}: of another run than the bag (run description '
                                f'{differs.removesuffix(":")}: not read; move it out of {path}')
    for verb in (['bag', 'info'], ['analyze', '--allow-damaged']):
        assert main([*verb, str(path)]) == 2
        err = _one_line_error(capsys, stranger, differs, 'not read')
        assert 'repair' not in err
    stranger.unlink()   # moved away, the bag reads as its own, damage said
    bag = Bag(path)
    data = [m.data for m in bag.messages(tolerate_damage=True)]
    assert 1400 < len(data) < 2000 and data == [_header(i) for i in range(len(data))]
    assert bag.damage and not any('another run' in str(e) for e in bag.damage)


def test_a_listed_file_of_another_run_is_refused(tmp_path, capsys):
    """One an older repair took in: metadata.yaml lists it, so the bag is inconsistent."""
    ours, theirs = {'run_id': 'a1', 'vehicle': VEHICLE}, {'run_id': 'b2', 'vehicle': VEHICLE}
    path = _recording(tmp_path / 'bag', ours, 2000, max_duration_s=0.5)
    stranger = path / 'bag_4.mcap'   # named as the bag's next file would be
    stranger.write_bytes((_recording(tmp_path / 'other', theirs, 300) / 'other_0.mcap')
                         .read_bytes())
    information = metadata.read(path)
    assert information['relative_file_paths'] == [f'bag_{i}.mcap' for i in range(4)]
    information['relative_file_paths'].append(stranger.name)
    information['files'].append(metadata.file_entry(stranger.name, 10**18, 299_000_000, 300))
    metadata.write(path, information)
    with pytest.raises(OtherRunFile) as error:
        Bag(path)
    assert str(error.value) == (
        f"{stranger}: of another run than the bag (run description differing in run_id b2 "
        f"(the bag's: a1)), yet {path / 'metadata.yaml'} lists it: the bag is inconsistent, "
        f"not read; move it out of {path} and run `sus bag repair`")
    assert main(['bag', 'info', str(path)]) == 2
    _one_line_error(capsys, stranger, 'inconsistent')
    stranger.unlink()   # as it says
    assert main(['bag', 'repair', str(path)]) == 0
    bag = Bag(path)
    assert bag.information['relative_file_paths'] == [f'bag_{i}.mcap' for i in range(4)]
    assert [m.data for m in bag.messages()] == [_header(i) for i in range(2000)]


@pytest.mark.parametrize('ours, theirs', [
    ({'run_id': 'a1', 'vehicle': VEHICLE}, None),   # a file rosbag2 wrote into sus's bag
    (None, {'run_id': 'b2', 'vehicle': VEHICLE}),   # and the other way round
])
def test_a_file_without_a_run_description_belongs_to_any_bag(tmp_path, ours, theirs):
    path = _recording(tmp_path / 'bag', ours, 2000, close=False, max_duration_s=0.5)
    listed = metadata.read(path)['relative_file_paths']
    unlisted = path / f'bag_{len(listed) + 1}.mcap'
    # Recorded later (a recording's messages never share their log times with another's:
    # those that do are a copy, sus.bag.reader.copies).
    unlisted.write_bytes((_recording(tmp_path / 'other', theirs, 300, start_ns=2 * 10**18)
                          / 'other_0.mcap').read_bytes())
    bag = Bag(path)
    data = [m.data for m in bag.messages(tolerate_damage=True)]
    assert len(data) > 1700 and data[-300:] == [_header(i) for i in range(300)]
    assert f'{unlisted}: not listed in metadata.yaml' in str(bag.damage[-1])
    assert 'sus bag repair` takes it in' in str(bag.damage[-1])


def test_differences_are_said_key_by_key():
    bag = {'run_id': 'a1', 'mode': 'lockstep', 'vehicle': VEHICLE}
    assert differences({**bag, 'run_id': 'b2', 'vehicle': {}}, bag) == [
        "run_id b2 (the bag's: a1)", 'vehicle']
    assert differences({'mode': 'lockstep', 'vehicle': VEHICLE, 'law': 'hybrid'}, bag) == [
        "run_id (none) (the bag's: a1)", "law hybrid (the bag's: (none))"]
    assert differences(dict(bag), bag) == [] and differences({}, bag) == []
    assert differences(bag, {}) == []
