"""Bags a killed recorder, a full disk, a bit flip or another tool leave: each read whole or
refused in one line, never silently half."""

import json
import os
import shutil
import struct
import subprocess
import sys
from collections import Counter

import numpy as np
import pytest
import yaml
from mcap.reader import make_reader
from rosbags.highlevel import AnyReader
from rosbags.typesys import Stores, get_typestore

from sus.bag import metadata, qos
from sus.bag.errors import BagError
from sus.bag.reader import Bag
from sus.bag.topics import APPLIED, COMMAND, PLANT_TOPICS
from sus.bag.writer import BagWriter
from sus.cli.main import main
from sus.topics import DIAGNOSTICS_TOPIC, JOINT_STATE, LOOP, PUBLISHED, LoopStatus, status_name
from sus_plant import CORNERS

STORE = get_typestore(Stores.ROS2_JAZZY)
HEADER = 'std_msgs/msg/Header'
#: What the graph gives of a remote publisher: DDS does not tell its history and depth.
OFFERED = [qos.profile(history='unknown', depth=0)]


def _header(i):
    header, time = STORE.types[HEADER], STORE.types['builtin_interfaces/msg/Time']
    return bytes(STORE.serialize_cdr(header(time(i // 1000, i % 1000 * 1_000_000), f'm{i}'),
                                     HEADER))


def _headers_bag(path, n, close=True, **options):
    """A bag of ``n`` headers on /h, 1 ms apart; without ``close`` as a killed recorder
    leaves it (what the OS holds, no summary, no final metadata.yaml)."""
    writer = BagWriter(path, custom={'mode': 'test'}, **options)
    topic = writer.add_topic('/h', HEADER)
    writer.offered(topic, OFFERED)
    for i in range(n):
        writer.write(topic, 10**18 + i * 1_000_000, _header(i))
    if close:
        writer.close()
    else:
        writer._stream.flush()
    return path


def _joint_state(k, position, velocity, effort, frame='', names=CORNERS):
    js = STORE.types[JOINT_STATE]
    header, time = STORE.types['std_msgs/msg/Header'], STORE.types['builtin_interfaces/msg/Time']
    message = js(header(time(k // 1000, k % 1000 * 1_000_000), frame), list(names),
                 *(np.asarray(v, dtype=float) for v in (position, velocity, effort)))
    return bytes(STORE.serialize_cdr(message, JOINT_STATE))


def _plant_bag(path, n=2000, custom=None, change=None, statuses=()):
    """A bag of the plant's topics over ``n`` steps of 1 ms; ``change(topic, k, data)``
    gives the bytes actually written; ``statuses`` (rosbags DiagnosticStatus) go on
    /diagnostics after them."""
    corner = np.arange(1, 9)
    with BagWriter(path, custom=custom) as writer:
        if statuses:
            _write_statuses(writer, n * 1_000_000 + 1, statuses)
        topics = [*PLANT_TOPICS, APPLIED, COMMAND]
        handles = {topic: writer.add_topic(topic, JOINT_STATE) for topic in topics}
        for k in range(n):
            x, v = 0.01 * np.sin(k / 50) * corner, 0.5 * np.cos(k / 50) * corner
            values = {topics[0]: (x, v, x * 1000), topics[1]: (x, v, []),
                      topics[2]: (0.5 * x, 0.5 * v, -x * 1e4), APPLIED: (np.ones(8), [], []),
                      COMMAND: (np.ones(8), [], [])}
            for topic, fields in values.items():
                data = _joint_state(k, *fields, frame='passive' if topic in (APPLIED, COMMAND)
                                    else '')
                if change is not None:
                    data = change(topic, k, data)
                writer.write(handles[topic], k * 1_000_000 + 1, data)
    return path


def _write_statuses(writer, log_time_ns, statuses):
    header, time = STORE.types['std_msgs/msg/Header'], STORE.types['builtin_interfaces/msg/Time']
    array = STORE.types['diagnostic_msgs/msg/DiagnosticArray'](header(time(0, 0), ''),
                                                               list(statuses))
    writer.write(writer.add_topic(DIAGNOSTICS_TOPIC, 'diagnostic_msgs/msg/DiagnosticArray'),
                 log_time_ns, bytes(STORE.serialize_cdr(array,
                                                        'diagnostic_msgs/msg/DiagnosticArray')))


def _plant_loop_status(**values):
    """A rosbags ``plant: loop`` status of ``values`` (LoopStatus attributes)."""
    status, pair = (STORE.types['diagnostic_msgs/msg/DiagnosticStatus'],
                    STORE.types['diagnostic_msgs/msg/KeyValue'])
    return status(1, status_name('plant', LOOP), '', 'plant',
                  [pair(LoopStatus.KEYS[name], str(value)) for name, value in values.items()])


def _one_line_error(capsys, *needles):
    err = capsys.readouterr().err
    assert err.count('\n') == 1, err
    for needle in needles:
        assert str(needle) in err, err
    return err


def _records(path):
    """[(offset, opcode, length)] of the top-level records of an MCAP file."""
    data = path.read_bytes()
    records, offset = [], 8
    while offset < len(data) - 8:
        opcode, length = struct.unpack_from('<BQ', data, offset)
        records.append((offset, opcode, length))
        offset += 9 + length
    return records


# -- 1. the file a killed recorder was writing -----------------------------------------


@pytest.fixture
def killed_split(tmp_path):
    """A bag split every 0.5 s whose recorder was killed: metadata.yaml lists the
    finished files only."""
    return _headers_bag(tmp_path / 'killsplit', 12000, close=False, max_duration_s=0.5)


def test_the_file_metadata_yaml_does_not_list_is_read_and_reported(killed_split, capsys):
    listed = metadata.read(killed_split)['relative_file_paths']
    unlisted = killed_split / f'killsplit_{len(listed)}.mcap'
    assert unlisted.is_file() and unlisted.name not in listed
    bag = Bag(killed_split)
    assert bag.files[-1] == unlisted
    data = [m.data for m in bag.messages(tolerate_damage=True)]
    assert len(data) > 11000 and data == [_header(i) for i in range(len(data))]
    assert any('not listed in metadata.yaml' in str(e) and str(unlisted) in str(e)
               for e in bag.damage)
    assert main(['bag', 'info', str(killed_split)]) == 1
    out = capsys.readouterr().out
    assert f'({len(listed) + 1} file(s)' in out and 'not listed in metadata.yaml' in out
    with pytest.raises(BagError, match='sus bag repair'):
        list(Bag(killed_split).messages())
    assert main(['analyze', str(killed_split)]) == 2
    _one_line_error(capsys, unlisted, 'sus bag repair')
    assert main(['bag', 'repair', str(killed_split)]) == 0
    repaired = Bag(killed_split)
    assert repaired.information['relative_file_paths'] == listed + [unlisted.name]
    assert [m.data for m in repaired.messages()] == data


@pytest.mark.parametrize('paths', [['/etc/x_0.mcap'], ['../other/other_0.mcap'],
                                   ['sub/bag_0.mcap'], ['..'], ['bag_0.mcap', 'bag_0.mcap'],
                                   'bag_0.mcap', 3, None])
def test_relative_file_paths_must_be_file_names_in_the_folder(tmp_path, capsys, paths):
    path = _headers_bag(tmp_path / 'bag', 10)
    other = _headers_bag(tmp_path / 'other', 20)
    (path / 'sub').mkdir()
    shutil.copy(other / 'other_0.mcap', path / 'sub' / 'bag_0.mcap')
    information = metadata.read(path)
    if paths is None:
        del information['relative_file_paths']
    else:
        information['relative_file_paths'] = paths
    metadata.write(path, information)
    with pytest.raises(BagError, match='relative_file_paths'):
        Bag(path)
    assert main(['bag', 'info', str(path)]) == 2
    _one_line_error(capsys, path / 'metadata.yaml', 'relative_file_paths')


# -- 2. offered QoS in metadata.yaml and the channels alike ------------------------------


@pytest.mark.parametrize('first', [0, 1])
def test_rosbags_reads_a_bag_of_publishers_that_offered_other_qos(tmp_path, first):
    """``first`` messages come before the offers are known (on a channel of the recorder's
    request, which rosbags does not read): the channels after say what metadata.yaml does."""
    writer = BagWriter(tmp_path / 'offered')
    topic = writer.add_topic('/h', HEADER)
    for i in range(10):
        if i == first:
            writer.offered(topic, OFFERED)
        writer.write(topic, i + 1, _header(i))
    writer.close()
    with AnyReader([tmp_path / 'offered'], default_typestore=STORE) as reader:
        assert sum(1 for _ in reader.messages()) == 10 - first
        assert reader.connections[0].ext.offered_qos_profiles[0].depth == 0
    assert len(list(Bag(tmp_path / 'offered').messages())) == 10
    with open(tmp_path / 'offered' / 'offered_0.mcap', 'rb') as stream:
        channels = make_reader(stream).get_summary().channels.values()
        assert [c.metadata['offered_qos_profiles'] for c in channels][first:] == [
            qos.dump(OFFERED)]


# -- 3. repair keeps what follows the damage ----------------------------------------------


@pytest.fixture
def many_chunks(tmp_path):
    path = _headers_bag(tmp_path / 'chunks', 16000, flush_period_s=0.1)
    chunks = [r for r in _records(path / 'chunks_0.mcap') if r[1] == 0x06]
    assert len(chunks) > 20
    return path, chunks


@pytest.mark.parametrize('where', ['body', 'length'])
def test_repair_keeps_every_intact_chunk_after_a_damaged_one(many_chunks, capsys, where):
    path, chunks = many_chunks
    file = path / 'chunks_0.mcap'
    offset, _, length = chunks[5]
    data = bytearray(file.read_bytes())
    # A flip in the body fails the chunk's CRC; one in its length field loses the framing.
    data[offset + 9 + length // 2 if where == 'body' else offset + 8] ^= 0x10
    file.write_bytes(bytes(data))
    assert main(['bag', 'repair', str(path)]) == 0
    out = capsys.readouterr().out
    recovered = [m.data for m in Bag(path).messages()]
    written = [_header(i) for i in range(16000)]
    lost = set(written) - set(recovered)
    assert 0 < len(lost) <= 16000 // len(chunks) * 2
    assert recovered == [header for header in written if header not in lost]
    assert f'dropped {len(lost)} messages' in out and f'byte offset {offset}' in out


def test_bag_info_counts_a_gap_in_the_stamps(many_chunks, capsys):
    # A loss in the middle of a bag of no reports (sus record, an offline bag) was said
    # nowhere: the gaps and missing columns were "-" for every bag.
    path, chunks = many_chunks
    file = path / 'chunks_0.mcap'
    offset, _, length = chunks[5]
    data = bytearray(file.read_bytes())
    data[offset + 9 + length // 2] ^= 0x10
    file.write_bytes(bytes(data))
    main(['bag', 'repair', str(path)])
    lost = 16000 - len(list(Bag(path).messages()))
    capsys.readouterr()
    main(['bag', 'info', str(path)])
    row = next(line for line in capsys.readouterr().out.splitlines() if line.startswith('/h '))
    assert row.split()[-2:] == ['1', str(lost)], row


def test_a_bag_repaired_with_a_hole_is_analysed_around_it_when_allowed(tmp_path, capsys):
    path = _plant_bag(tmp_path / 'hole', n=3000)
    file = path / 'hole_0.mcap'
    chunks = [r for r in _records(file) if r[1] == 0x06]
    offset, _, length = chunks[len(chunks) // 2]
    data = bytearray(file.read_bytes())
    data[offset + 9 + length // 2] ^= 0x01
    file.write_bytes(bytes(data))
    assert main(['bag', 'repair', str(path)]) == 0
    capsys.readouterr()
    # The steps of which the bag holds each plant topic: 1 ms apart, logged 1 ns after.
    held = Counter((m.log_time_ns - 1) // 1_000_000 for m in Bag(path).messages()
                   if m.topic in PLANT_TOPICS)
    whole = [k for k in range(3000) if held[k] == len(PLANT_TOPICS)]
    lost = sorted(set(range(3000)) - set(whole))
    assert len(lost) > 100 and lost == list(range(lost[0], lost[-1] + 1))
    before, after = lost[0] - 1, lost[-1] + 1
    longest = (0, before) if before + 1 >= 3000 - after else (after, 2999)
    gap = f'a gap of {len(lost)} steps after {before / 1000:.3f} s'
    span = f'{longest[0] / 1000:.3f} s to {longest[1] / 1000:.3f} s'
    assert main(['analyze', str(path)]) == 2
    assert capsys.readouterr().err == (
        f'sus analyze: error: {path}: the bag has {gap}; --allow-damaged analyses the '
        f'longest stretch without one, {span}\n')
    assert main(['analyze', str(path), '--allow-damaged', '--json']) == 0
    captured = capsys.readouterr()
    other = (after, 2999) if longest[0] == 0 else (0, before)
    assert captured.err == (
        f'sus analyze: warning: {path}: the bag has {gap}: analysed the longest stretch '
        f'without one, {span}; left out {other[0] / 1000:.3f} s to {other[1] / 1000:.3f} s\n')
    metrics = json.loads(captured.out)[str(path)]['passive']
    assert metrics['covered_s'] == pytest.approx((longest[1] - longest[0] + 1) / 1000)


def test_analyze_says_when_the_bag_covers_less_than_the_run(tmp_path, capsys):
    path = _plant_bag(tmp_path / 'part', custom={'duration_s': 4.0})
    assert main(['analyze', str(path), '--json']) == 0
    captured = capsys.readouterr()
    assert captured.err.count('\n') == 1
    assert 'warning' in captured.err and '2.000 s of the run\'s 4.0 s' in captured.err
    metrics = json.loads(captured.out)[str(path)]
    assert metrics['passive']['covered_s'] == pytest.approx(2.0)
    whole = _plant_bag(tmp_path / 'whole', custom={'duration_s': 2.0})
    assert main(['analyze', str(whole), '--json']) == 0
    assert capsys.readouterr().err == ''


# -- 4. JointStates the analysis cannot place ---------------------------------------------


@pytest.mark.parametrize('bad, needle', [
    (lambda k: _joint_state(k, np.zeros(7), np.zeros(9), []), 'position has 7 values, not 8'),
    (lambda k: _joint_state(k, np.zeros(8), np.zeros(8), [], names=CORNERS[::-1]),
     'corner names'),
])
def test_a_joint_state_the_analysis_cannot_place_is_refused(tmp_path, capsys, bad, needle):
    body = list(PLANT_TOPICS)[1]

    def change(topic, k, data):
        return bad(k) if topic == body and k == 1000 else data

    path = _plant_bag(tmp_path / 'bad', change=change)
    assert main(['analyze', str(path)]) == 2
    _one_line_error(capsys, path, body, 'log time 1000000001', needle)


def test_another_type_on_a_plant_topic_is_refused(tmp_path, capsys):
    path = tmp_path / 'string'
    with BagWriter(path) as writer:
        handle = writer.add_topic(list(PLANT_TOPICS)[0], 'std_msgs/msg/String')
        writer.write(handle, 1, bytes(STORE.serialize_cdr(
            STORE.types['std_msgs/msg/String'](data='hi'), 'std_msgs/msg/String')))
    assert main(['analyze', str(path)]) == 2
    _one_line_error(capsys, 'std_msgs/msg/String', JOINT_STATE)


def test_a_message_that_does_not_deserialise_is_one_line(tmp_path, capsys):
    suspension = list(PLANT_TOPICS)[0]

    def change(topic, k, data):
        if topic != suspension or k != 10:
            return data
        data = bytearray(data)
        names_at = (16 + struct.unpack_from('<I', data, 12)[0] + 3) & ~3
        struct.pack_into('<I', data, names_at, 0x7fffffff)
        return bytes(data)

    path = _plant_bag(tmp_path / 'huge', n=50, change=change)
    assert main(['analyze', str(path)]) == 2
    _one_line_error(capsys, path, suspension, 'cannot be deserialised')


# -- 5. the run description ---------------------------------------------------------------


def _edit_custom(path, key, text):
    information = metadata.read(path)
    information['custom_data'][key] = text
    metadata.write(path, information)


def test_a_vehicle_description_cut_short_is_refused(tmp_path, capsys):
    path = _plant_bag(tmp_path / 'cut', n=100,
                      custom={'vehicle': {'vehicle.sprung_mass_kg': 21000.0,
                                          'vehicle.track_width_m': 2.4}})
    _edit_custom(path, 'vehicle', '{vehicle.sprung_mass_kg: 21000.0, vehicle.tr')
    assert main(['analyze', str(path)]) == 2
    _one_line_error(capsys, path / 'metadata.yaml', 'custom_data vehicle', 'not valid YAML')


def test_a_description_that_is_no_mapping_is_refused(tmp_path, capsys):
    path = _plant_bag(tmp_path / 'list', n=100, custom={'vehicle': [1, 2]})
    assert main(['analyze', str(path)]) == 2
    _one_line_error(capsys, path, 'vehicle')


def test_metadata_yaml_and_the_file_disagreeing_on_the_run_is_refused(tmp_path, capsys):
    path = _plant_bag(tmp_path / 'twice', n=100,
                      custom={'vehicle': {'vehicle.sprung_mass_kg': 21000.0}})
    _edit_custom(path, 'vehicle', '{vehicle.sprung_mass_kg: 30000.0}')
    assert main(['analyze', str(path)]) == 2
    _one_line_error(capsys, path / 'metadata.yaml', path / 'twice_0.mcap', 'vehicle')


# -- 6. a cut summary ---------------------------------------------------------------------


def test_a_file_cut_in_its_summary_is_damaged_and_repaired(tmp_path, capsys):
    path = _headers_bag(tmp_path / 'tail', 2000)
    file = path / 'tail_0.mcap'
    os.truncate(file, file.stat().st_size - 1)
    assert main(['bag', 'info', str(path)]) == 1
    assert 'summary' in capsys.readouterr().out
    assert main(['bag', 'repair', str(path)]) == 0
    assert 'rewrote 2000' in capsys.readouterr().out
    with open(file, 'rb') as stream:
        assert sum(1 for _ in make_reader(stream).iter_messages()) == 2000
    with AnyReader([path], default_typestore=STORE) as reader:
        assert sum(1 for _ in reader.messages()) == 2000


# -- 7. repair of a whole bag, and what a rewrite keeps -----------------------------------


def test_repair_leaves_a_complete_bag_as_it_is(tmp_path, capsys):
    path = _headers_bag(tmp_path / 'whole', 3000, max_duration_s=1.0)
    before = {p.name: p.read_bytes() for p in path.iterdir()}
    assert main(['bag', 'repair', str(path)]) == 0
    assert 'complete' in capsys.readouterr().out
    assert {p.name: p.read_bytes() for p in path.iterdir()} == before


def test_a_rewritten_metadata_yaml_keeps_the_offered_qos(killed_split):
    assert main(['bag', 'repair', str(killed_split)]) == 0
    topics = metadata.read(killed_split)['topics_with_message_count']
    assert [t['topic_metadata']['offered_qos_profiles'] for t in topics] == [OFFERED]


# -- 8. a full disk; counts from the files ------------------------------------------------


def test_a_full_disk_while_writing_metadata_yaml_is_one_line(killed_split, monkeypatch,
                                                             capsys):
    from pathlib import Path

    before = (killed_split / 'metadata.yaml').read_bytes()
    real = Path.write_text

    def disk_full(self, text, *args, **kwargs):
        if self.name != 'metadata.yaml.tmp':
            return real(self, text, *args, **kwargs)
        real(self, '')
        raise OSError(28, 'No space left on device')

    monkeypatch.setattr(Path, 'write_text', disk_full)
    assert main(['bag', 'repair', str(killed_split)]) == 2
    _one_line_error(capsys, killed_split / 'metadata.yaml', 'No space left on device',
                    'left as it was')
    assert not (killed_split / 'metadata.yaml.tmp').exists()
    assert (killed_split / 'metadata.yaml').read_bytes() == before


def test_bag_info_counts_what_the_files_hold(tmp_path, capsys):
    diagnostic_array = STORE.types['diagnostic_msgs/msg/DiagnosticArray']
    status, pair = (STORE.types['diagnostic_msgs/msg/DiagnosticStatus'],
                    STORE.types['diagnostic_msgs/msg/KeyValue'])
    header, time = STORE.types['std_msgs/msg/Header'], STORE.types['builtin_interfaces/msg/Time']
    report = diagnostic_array(header(time(0, 0), ''), [status(
        0, status_name('source', PUBLISHED), '', '',
        [pair('/h', '10'), pair(DIAGNOSTICS_TOPIC, '1')])])
    path = tmp_path / 'counted'
    with BagWriter(path) as writer:
        h = writer.add_topic('/h', HEADER)
        d = writer.add_topic(DIAGNOSTICS_TOPIC, 'diagnostic_msgs/msg/DiagnosticArray')
        for i in range(10):
            writer.write(h, i + 1, _header(i))
        writer.write(d, 20, bytes(STORE.serialize_cdr(
            report, 'diagnostic_msgs/msg/DiagnosticArray')))
    information = metadata.read(path)
    information['topics_with_message_count'][0]['message_count'] = 7
    metadata.write(path, information)
    # The table and the check count the files; metadata.yaml disagreeing is said.
    assert main(['bag', 'info', str(path)]) == 1
    out = capsys.readouterr().out.splitlines()
    line = next(x for x in out if x.startswith('  /h '))
    assert line.split()[1:] == ['10', '10', 'complete']
    assert [x for x in out if x.startswith('damaged:')] == [
        f"damaged: {path / 'metadata.yaml'}: message counts other than those the files hold "
        f"(topic /h 7 against 10): the bag is inconsistent; `sus bag repair` rewrites it from "
        f"the files"]


@pytest.mark.parametrize('edit, differing', [
    (lambda info: info.update(message_count=9999), 'message_count 9999 against 2001'),
    (lambda info: info['topics_with_message_count'][0].update(message_count=9999),
     'topic /h 9999 against 2001'),
    (lambda info: info['files'][0].update(message_count=9999),
     'file counts_0.mcap 9999 against 2001'),
    (lambda info: info['topics_with_message_count'].clear(), 'topic /h none against 2001'),
])
def test_metadata_yaml_counts_other_than_the_files_are_an_inconsistent_bag(
        tmp_path, capsys, edit, differing):
    path = _headers_bag(tmp_path / 'counts', 2001)
    information = metadata.read(path)
    edit(information)
    metadata.write(path, information)
    said = (f"{path / 'metadata.yaml'}: message counts other than those the files hold "
            f"({differing}): the bag is inconsistent; `sus bag repair` rewrites it from the "
            f"files")
    assert main(['bag', 'info', str(path)]) == 1
    out = capsys.readouterr().out
    assert out.count('damaged:') == 1 and f'damaged: {said}\n' in out
    with pytest.raises(BagError) as error:
        list(Bag(path).messages())
    assert str(error.value) == said
    bag = Bag(path)
    assert len(list(bag.messages(tolerate_damage=True))) == 2001
    assert list(map(str, bag.damage)) == [said]
    assert main(['bag', 'repair', str(path)]) == 0
    # A count above what the files hold is what the bag may have lost: said, and kept.
    more = [f"{path / 'metadata.yaml'} said more than the files hold: {differing} (kept as "
            'metadata.yaml.damaged)'] if 'none' not in differing else []
    assert capsys.readouterr().out.splitlines() == [
        'counts_0.mcap: complete, 2001 messages', *more, f"wrote {path / 'metadata.yaml'}"]
    assert main(['bag', 'info', str(path)]) == 0
    assert metadata.read(path)['message_count'] == 2001


def test_a_cut_file_is_not_held_against_the_counts_of_metadata_yaml(tmp_path):
    """What a cut file lost is its damage: its count is not compared."""
    path = _headers_bag(tmp_path / 'cut', 2000, max_duration_s=1.0)
    file = path / 'cut_1.mcap'
    os.truncate(file, file.stat().st_size // 2)
    bag = Bag(path)
    assert 1000 < len(list(bag.messages(tolerate_damage=True))) < 2000
    assert [type(e).__name__ for e in bag.damage] == ['DamagedFile']


# -- 9. no MCAP file; one file under two names --------------------------------------------


VERBS = [(['bag', 'info'], 'sus bag info'), (['analyze'], 'sus analyze'),
         (['analyze', '--allow-damaged'], 'sus analyze')]


@pytest.mark.parametrize('content', [b'', b'hello\n', b'\x89MCAP0\r'])
def test_a_file_that_is_no_mcap_at_all_has_nothing_to_recover(tmp_path, capsys, content):
    """Empty, text, cut within its magic: said as `sus play` says it, not sent to repair."""
    single = tmp_path / 'single.mcap'
    single.write_bytes(content)
    path = _headers_bag(tmp_path / 'bag', 10)
    file = path / 'bag_1.mcap'   # a file beside the bag's, as a killed split leaves
    file.write_bytes(content)
    for bag, named in ((single, single), (path, file)):
        for verb, command in VERBS:
            assert main([*verb, str(bag)]) == 2
            assert capsys.readouterr().err == \
                f'{command}: error: {named}: not an MCAP file\n'
    before = {p.name: p.read_bytes() for p in path.iterdir()}
    assert main(['bag', 'repair', str(path)]) == 2
    assert capsys.readouterr().err == (
        f'sus bag repair: error: {file}: not an MCAP file: nothing in it to recover; move it '
        f'out of {path} and repair again\n')
    assert {p.name: p.read_bytes() for p in path.iterdir()} == before


@pytest.mark.parametrize('link', [os.symlink, os.link])
def test_a_file_under_two_names_is_refused(tmp_path, capsys, link):
    """A link beside its target would have its messages read twice, and repair list both."""
    path = _headers_bag(tmp_path / 'twice', 2001)
    (path / 'twice_0.mcap').rename(path / 'real.mcap')
    link('real.mcap' if link is os.symlink else path / 'real.mcap', path / 'twice_0.mcap')
    said = (f'{path / "twice_0.mcap"} and {path / "real.mcap"} are one file under two names '
            f'(a link): its messages would be read twice; keep one of the names')
    with pytest.raises(BagError) as error:
        Bag(path)
    assert str(error.value) == said
    before = {p.name: p.read_bytes() for p in path.iterdir()}
    for verb, command in [*VERBS, (['bag', 'repair'], 'sus bag repair')]:
        assert main([*verb, str(path)]) == 2
        assert capsys.readouterr().err == f'{command}: error: {said}\n'
    assert {p.name: p.read_bytes() for p in path.iterdir()} == before
    (path / 'twice_0.mcap').unlink()   # one name kept
    (path / 'real.mcap').rename(path / 'twice_0.mcap')
    assert len(list(Bag(path).messages())) == 2001


# -- 10. one line, not a traceback --------------------------------------------------------


def test_repair_in_a_read_only_folder_is_one_line(tmp_path, monkeypatch, capsys):
    from pathlib import Path

    import sus.bag.repair

    path = _headers_bag(tmp_path / 'ro', 3000, close=False)

    def read_only(*args, **kwargs):
        raise OSError(30, 'Read-only file system')

    monkeypatch.setattr(sus.bag.repair, '_rewrite', read_only)
    monkeypatch.setattr(Path, 'unlink', read_only)
    assert main(['bag', 'repair', str(path)]) == 2
    _one_line_error(capsys, path / 'ro_0.mcap', 'Read-only file system', 'left as it was')


def test_analyze_into_a_folder_it_cannot_write_fails_before_the_analysis(tmp_path, capsys,
                                                                         monkeypatch):
    import sus.bag.analyze

    path = _plant_bag(tmp_path / 'bag', n=100)
    (tmp_path / 'file').write_text('')
    monkeypatch.setattr(sus.bag.analyze, 'read_recording', None)   # never reached
    assert main(['analyze', str(path), '--out', str(tmp_path / 'file' / 'out')]) == 2
    _one_line_error(capsys, tmp_path / 'file' / 'out')


def test_a_binary_metadata_yaml_is_one_line(tmp_path, capsys):
    path = _headers_bag(tmp_path / 'binary', 10)
    (path / 'metadata.yaml').write_bytes(bytes(range(128, 256)))
    assert main(['bag', 'info', str(path)]) == 2
    _one_line_error(capsys, path / 'metadata.yaml')


def test_bag_info_into_a_closed_pipe_is_quiet(tmp_path):
    path = _plant_bag(tmp_path / 'bag', n=200)
    result = subprocess.run(f'{sys.executable} -m sus.cli.main bag info {path} | head -1',
                            shell=True, capture_output=True, text=True, timeout=120)
    assert result.stdout.startswith('bag: ') and result.stderr == ''


# -- 11. what info and help say -----------------------------------------------------------


def test_bag_info_says_each_damage_once(tmp_path, capsys):
    path = _headers_bag(tmp_path / 'killed', 3000, close=False)
    assert main(['bag', 'info', str(path)]) == 1
    assert capsys.readouterr().out.count('damaged:') == 1


def test_bag_help_is_a_whole_sentence():
    from sus.cli.main import build_parser

    parser = build_parser(['bag'])
    verb = parser._subparsers._group_actions[0].choices['bag']
    assert verb.description.endswith('.') and 'repair' in verb.description


def test_repair_says_what_metadata_yaml_listed_beyond_the_files_and_keeps_it(tmp_path, capsys):
    # A cut file lost messages its summary no longer counts: repair said only how many it
    # kept, and rewrote metadata.yaml, the one count of what was lost, over it.
    path = _headers_bag(tmp_path / 'cut', 16000, flush_period_s=0.1)
    listed = (path / 'metadata.yaml').read_text()
    file = path / 'cut_0.mcap'
    os.truncate(file, file.stat().st_size // 2)
    assert main(['bag', 'repair', str(path)]) == 0
    kept = len(list(Bag(path).messages()))
    assert f'said more than the files hold: message_count 16000 against {kept}; ' \
           f'topic /h 16000 against {kept}; file cut_0.mcap 16000 against {kept} ' \
           '(kept as metadata.yaml.damaged)' in capsys.readouterr().out
    assert (path / 'metadata.yaml.damaged').read_text() == listed
    # Again: the bag whole now, nothing more kept.
    assert main(['bag', 'repair', str(path)]) == 0
    assert 'left as it was' in capsys.readouterr().out
    assert sorted(p.name for p in path.iterdir()) == [
        'cut_0.mcap', 'cut_0.mcap.damaged', 'metadata.yaml', 'metadata.yaml.damaged']


def test_repair_says_a_file_metadata_yaml_lists_that_is_not_there(tmp_path, capsys):
    # Moved away, or on a disk not mounted: it was left out of the new metadata.yaml
    # without a word, and sus bag info then found the bag whole.
    path = _headers_bag(tmp_path / 'gone', 300)
    document = yaml.safe_load((path / 'metadata.yaml').read_text())
    information = document['rosbag2_bagfile_information']
    information['relative_file_paths'].append('gone_1.mcap')
    information['files'].append({**information['files'][0], 'path': 'gone_1.mcap'})
    (path / 'metadata.yaml').write_text(yaml.safe_dump(document))
    assert main(['bag', 'repair', str(path)]) == 0
    assert 'said more than the files hold: gone_1.mcap listed, not in the folder; file ' \
           'gone_1.mcap 300 against 0 (kept as metadata.yaml.damaged)' in capsys.readouterr().out


def test_repair_of_a_killed_writers_bag_keeps_no_metadata_yaml_that_said_less(tmp_path, capsys):
    # A writer killed leaves the metadata.yaml of its start: fewer messages, no loss.
    path = _headers_bag(tmp_path / 'killed', 300)
    document = yaml.safe_load((path / 'metadata.yaml').read_text())
    information = document['rosbag2_bagfile_information']
    information['message_count'] = information['files'][0]['message_count'] = 0
    information['topics_with_message_count'][0]['message_count'] = 0
    (path / 'metadata.yaml').write_text(yaml.safe_dump(document))
    assert main(['bag', 'repair', str(path)]) == 0
    assert 'said more' not in capsys.readouterr().out
    assert not (path / 'metadata.yaml.damaged').exists()


def test_analyze_says_the_steps_the_plant_took_on_a_stale_road(tmp_path, capsys):
    # A road stopped for 5 s: 5122 steps on a road held still, analysed without a word.
    path = _plant_bag(tmp_path / 'stale', statuses=[_plant_loop_status(
        mode='realtime', steps=2000, road_samples_late=1500)])
    assert main(['analyze', str(path), '--json']) == 0
    assert capsys.readouterr().err == (
        f'sus analyze: warning: {path}: the plant stepped on a stale road at 1500 steps (its '
        f'last status): the figures include them\n')
    path = _plant_bag(tmp_path / 'fresh', statuses=[_plant_loop_status(
        mode='realtime', steps=2000, road_samples_late=0)])
    assert main(['analyze', str(path), '--json']) == 0
    assert capsys.readouterr().err == ''


@pytest.mark.parametrize('plant_said', [True, False])
def test_analyze_of_a_run_that_ended_before_its_first_step_says_so(tmp_path, capsys,
                                                                   plant_said):
    # It asked whether this was a recording of the plant at all; killed while the plant
    # waited for its recorder, the bag holds no status of its loop, only the run's
    # description.
    path = tmp_path / 'unstepped'
    with BagWriter(path, custom={} if plant_said else {'run_id': 'run-1'}) as writer:
        if plant_said:
            _write_statuses(writer, 1, [_plant_loop_status(mode='realtime', steps=0)])
    assert main(['analyze', str(path), '--json']) == 2
    _one_line_error(capsys, f'{path}: the plant recorded no step: its run ended before the '
                            f'first')


@pytest.mark.parametrize('topic', [APPLIED, *PLANT_TOPICS])
def test_a_bag_holding_a_value_that_is_no_number_is_refused_naming_topic_and_time(
        tmp_path, capsys, topic):
    # A NaN applied current was dropped as a current not yet known, every metric as from
    # the intact bag, exit 0; a NaN state was refused as "acceleration must be finite ... at
    # flat index 498: np.float64(nan)".
    def nan_at_500(name, k, data):
        if (name, k) != (topic, 500):
            return data
        nan = np.full(8, np.nan)
        return _joint_state(k, nan, [], []) if name == APPLIED else _joint_state(k, nan, nan,
                                                                                nan)

    path = _plant_bag(tmp_path / 'nan', change=nan_at_500)
    assert main(['analyze', str(path), '--json']) == 2
    _one_line_error(capsys, f'{path}: {topic}: 1 message(s) hold a value that is no finite '
                            'number, the first stamped 0.500 s: not a recording of the plant')
