"""Repairing a bag whose writer was killed: complete each cut MCAP file, rewrite metadata.yaml.

A damaged file is read past its damage (sus.bag.records.salvage: a damaged chunk skipped,
reading resumed at the next whole one); its schemas, channels, metadata and complete
messages are written to a new file beside it, which is read back and checked, and only
then takes the original's name, the original being kept as ``<name>.mcap.damaged``. A
channel or schema whose definition was in a damaged chunk is taken from wherever else the
file holds it (a later chunk, the summary section when that is whole); the messages of a
channel defined nowhere readable are skipped, and counted. A repair that fails (a full
disk) leaves the original as it was, and one never replaces a kept original. metadata.yaml
is then rebuilt from all files, the offered QoS of the old one kept, so that rosbag2,
rosbags and sus read the bag again; an old one that listed more than the files hold (the
one count of what a cut file lost, a file not there) is kept as ``metadata.yaml.damaged``,
and what it said is said. A complete bag (every file whole and listed, with the
message counts metadata.yaml gives) is left as it is.

A file of another run (its ``sus`` record's run description differing from the bag's:
another run_id, vehicle, ...) is never taken in: repair refuses the bag, touching nothing,
until it is moved away. Files without a run description (rosbag2's) belong to any bag. A
bag holding a file that is no MCAP file at all (nothing in it to recover), one file
under two names (a link), or two files holding the same messages (a copy of one beside it,
sus.bag.reader.copies), is refused too, as the reader refuses it.
"""

import contextlib
import io
import os
import zlib
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path

from mcap.opcode import Opcode
from mcap.reader import make_reader
from mcap.records import Channel, Message, Metadata, Schema
from mcap.stream_reader import StreamReader
from mcap.writer import CompressionType, Writer

from sus.bag import metadata, qos
from sus.bag.errors import BagError, CopiedFile, DamagedFile, NotMcapFile
from sus.bag.reader import _file_index, check_files, copies, other_runs
from sus.bag.records import _FOOTER, MAGIC, salvage
from sus.bag.writer import CHUNK_SIZE_BYTES, LIBRARY, Topic


@dataclass
class FileReport:
    """What repair found in one file: messages kept, and the damage if there was some.

    ``damage`` holds (DamagedFile, the offset reading resumed at or None) per stretch
    skipped, and one for the messages skipped as their channel is defined nowhere readable;
    ``dropped`` the messages lost with them, where the file's summary said how many it held
    (None where it cannot say: cut off, or no summary).
    """

    path: Path
    message_count: int
    damage: list = field(default_factory=list)
    dropped: int = None


class _Contents:
    """Everything a file holds that a rewrite or metadata.yaml needs: its data section's
    records, and for a damaged one the definitions of its summary."""

    def __init__(self):
        self.schemas = {}
        self.channels = {}
        self.metadata = []
        self.messages = []
        self.damage = []
        self.first_message_at = {}   # {channel id: offset of the record of its first message}

    @classmethod
    def of(cls, path):
        contents = cls()
        try:
            for offset, record in salvage(path):
                if isinstance(record, Message):
                    contents.messages.append(record)
                    contents.first_message_at.setdefault(record.channel_id, offset)
                elif isinstance(record, Schema):
                    contents.schemas[record.id] = record
                elif isinstance(record, Channel):
                    contents.channels[record.id] = record
                elif isinstance(record, Metadata):
                    contents.metadata.append(record)
                elif isinstance(record, DamagedFile):
                    contents.damage.append((record, offset))
        except DamagedFile as error:   # not an MCAP file at all
            contents.damage.append((error, None))
        return contents

    def define(self, schemas, channels):
        """Take the schemas and channels {id: record} the data section lost (in a damaged
        chunk: each is written once per file, in the chunk of its first message) from
        ``schemas`` and ``channels``, the summary's."""
        self.schemas = {**schemas, **self.schemas}
        self.channels = {**channels, **self.channels}

    def skip_undefined(self, path):
        """Drop the messages of the channels of ``path`` that nothing readable defines (or
        whose schema it does not), counted in one more damage entry: readers refuse them."""
        self.channels = {key: channel for key, channel in self.channels.items()
                         if not channel.schema_id or channel.schema_id in self.schemas}
        skipped = Counter(m.channel_id for m in self.messages
                          if m.channel_id not in self.channels)
        if not skipped:
            return
        self.messages = [m for m in self.messages if m.channel_id in self.channels]
        ids = sorted(skipped)
        which = f'channel {ids[0]}' if len(ids) == 1 else \
            f'channels {", ".join(map(str, ids))}'
        reason = (f'{skipped.total()} messages on {which} skipped, no readable record of the '
                  f'file defining {"it" if len(ids) == 1 else "them"}, the first')
        self.damage.append((DamagedFile(path, min(map(self.first_message_at.get, ids)),
                                        reason), None))

    def offer(self, offered):
        """Let the channels say the QoS of ``offered`` {topic: profiles} (the old
        metadata.yaml's: a killed recorder learnt them after it made its first channels)."""
        for channel in self.channels.values():
            if channel.topic in offered:
                channel.metadata = {**channel.metadata,
                                    'offered_qos_profiles': qos.dump(offered[channel.topic])}

    @property
    def custom(self):
        """The run description of the file's ``sus`` record, {} if it has none."""
        return next((m.metadata for m in self.metadata if m.name == metadata.CUSTOM_RECORD),
                    {})


def repair(folder):
    """Repair the bag in ``folder``; a Repair says what it did."""
    folder = Path(folder)
    if not folder.is_dir():
        raise BagError(f'{folder}: not a bag folder')
    paths = sorted(folder.glob('*.mcap'), key=_file_index)
    if not paths:
        raise BagError(f'{folder}: no .mcap file to repair')
    try:
        check_files(paths)
    except NotMcapFile as error:
        raise BagError(f'{error}: nothing in it to recover; move it out of {folder} and '
                       f'repair again') from None
    listed = _listed(folder)
    _refuse_other_runs(folder, paths, listed)
    for earlier, later, first in copies(paths):
        raise CopiedFile(earlier, later, first, f'not taken in, left as they are; move one '
                         f'of them out of {folder} and repair again')
    offered = _offered(listed)
    reports, files, topics, custom, counted = [], [], {}, {}, {}
    for path in paths:
        contents = _Contents.of(path)
        if contents.damage:
            contents.define(*_summary_definitions(path))
            contents.skip_undefined(path)
        contents.offer(offered)
        report = FileReport(path, len(contents.messages), contents.damage)
        if contents.damage:
            report.dropped = _dropped(path, contents)
            _replace(contents, path)
        reports.append(report)
        files.append(_file_entry(path, contents.messages))
        _count_topics(contents, topics)
        counted[path.name] = Counter(contents.channels[m.channel_id].topic
                                     for m in contents.messages
                                     if m.channel_id in contents.channels)
        custom = custom or contents.custom
    names = [path.name for path in paths]
    untrue = [] if listed is None else [
        *(f'{name} listed, not in the folder' for name in _listed_names(listed)
          if name not in names),
        *metadata.count_differences(listed, counted, lost_only=True)]
    whole = listed is not None and not any(r.damage for r in reports) and \
        listed.get('relative_file_paths') == names and \
        not metadata.count_differences(listed, counted)
    kept = None
    if not whole:
        if untrue:   # what it said of the bag before is evidence of what the bag lost
            kept = _keep(folder / metadata.FILE_NAME)
        metadata.write(folder, metadata.bag_information(files, list(topics.values()), custom))
    return Repair(reports, not whole, untrue, kept)


@dataclass
class Repair:
    """What a repair did: ``reports`` (a FileReport per MCAP file, in order), whether
    metadata.yaml was ``rewritten``, what the old one said that the files do not hold
    (``untrue``: '<what> <listed> against <held>' of a count above what they hold, or a
    file listed that is not there) and the name it is ``kept`` under (None if not kept)."""

    reports: list
    rewritten: bool
    untrue: list
    kept: str = None


def _listed_names(listed):
    names = listed.get('relative_file_paths')
    return [name for name in names if isinstance(name, str)] if isinstance(names, list) else []


def _keep(path):
    """Keep ``path`` beside itself as ``<name>.damaged`` (or .damaged.1, ...: never over one
    kept before); its new name."""
    for index in range(1000):
        kept = path.with_name(path.name + '.damaged' + (f'.{index}' if index else ''))
        try:
            os.link(path, kept)
            return kept.name
        except FileExistsError:
            continue
        except OSError as error:
            raise BagError(f'{path}: cannot keep it before it is rewritten '
                           f'({error.strerror}); the bag is left as it was') from None
    raise BagError(f'{path}: a thousand kept copies beside it already: move them away')


def _refuse_other_runs(folder, paths, listed):
    """BagError naming the first of ``paths`` whose run description is another run's than
    the bag's (sus.bag.reader.other_runs, which the reader refuses too)."""
    for path, differing in other_runs(folder, paths, listed).items():
        raise BagError(
            f'{path}: of another run than the bag (run description differing in '
            f'{", ".join(differing)}): not taken in, left as it is; move it out of {folder} '
            f'and repair again')


def _summary_definitions(path):
    """(schemas, channels) {id: record} of the summary section of ``path``; empty if it has
    none or it is not whole (the footer or magic cut, its CRC failing)."""
    tail = _FOOTER.size + len(MAGIC)
    try:
        with open(path, 'rb') as stream:
            size = stream.seek(0, os.SEEK_END)
            stream.seek(max(size - tail, 0))
            footer = stream.read()
            if size < len(MAGIC) + tail or footer[-len(MAGIC):] != MAGIC:
                return {}, {}
            opcode, _, start, _, crc = _FOOTER.unpack(footer[:_FOOTER.size])
            if opcode != Opcode.FOOTER or not len(MAGIC) < start <= size - tail:
                return {}, {}
            stream.seek(start)
            summary = stream.read()
    except OSError:
        return {}, {}
    if crc and zlib.crc32(summary[:-len(MAGIC) - 4]) != crc:
        return {}, {}
    try:
        records = list(StreamReader(io.BytesIO(summary), skip_magic=True).records)
    except Exception:   # a summary without a CRC, damaged: mcap raises several kinds
        return {}, {}
    return ({r.id: r for r in records if isinstance(r, Schema)},
            {r.id: r for r in records if isinstance(r, Channel)})


def _listed(folder):
    """The bag's metadata.yaml as it is, None if there is none or it does not read."""
    try:
        return metadata.read(folder)
    except BagError:
        return None


def _offered(listed):
    """{topic: offered QoS profiles} of ``listed`` (the old metadata.yaml, or None)."""
    entries = (listed or {}).get('topics_with_message_count')
    topics = [entry.get('topic_metadata') for entry in entries if isinstance(entry, dict)] \
        if isinstance(entries, list) else []
    return {topic['name']: topic['offered_qos_profiles'] for topic in topics
            if isinstance(topic, dict) and topic.get('name') and
            topic.get('offered_qos_profiles')}


def _dropped(path, contents):
    """Messages the file's summary counts that ``contents`` lacks, None without one."""
    try:
        with open(path, 'rb') as stream:
            count = make_reader(stream).get_summary().statistics.message_count
    except Exception:   # no summary (a cut file) or a damaged one: mcap raises several kinds
        return None
    return count - len(contents.messages)


def _replace(contents, path):
    """Rewrite the damaged file ``path`` from ``contents``, keeping the original as
    ``<name>.damaged``; BagError, the original untouched, if that cannot be done whole."""
    kept = path.with_name(path.name + '.damaged')
    if kept.exists():
        raise BagError(f'{path}: damaged, and {kept.name} is already kept beside it: move '
                       'one of them away first (repair never replaces a kept original)')
    new = path.with_name(path.name + '.repairing')
    try:
        _rewrite(contents, new, path.name)
        written = _Contents.of(new)
        if written.damage or len(written.messages) != len(contents.messages):
            raise BagError(f'{new}: the rewritten file does not read back whole '
                           f'({len(written.messages)} of {len(contents.messages)} messages)')
        os.link(path, kept)
        os.replace(new, path)
    except OSError as error:
        raise BagError(f'{path}: cannot write its repaired copy ({error.strerror}); the '
                       'original is left as it was') from None
    finally:
        with contextlib.suppress(OSError):   # a read-only folder has none to remove
            new.unlink(missing_ok=True)


def _rewrite(contents, path, name):
    """Write ``contents`` as a whole MCAP file at ``path``, to be named ``name``, ending as
    rosbag2 ends a file: with the ``rosbag2`` record of its metadata."""
    with open(path, 'wb') as stream:
        writer = Writer(stream, chunk_size=CHUNK_SIZE_BYTES, compression=CompressionType.ZSTD)
        writer.start(profile='ros2', library=LIBRARY)
        schema_ids = {old: writer.register_schema(s.name, s.encoding, s.data)
                      for old, s in contents.schemas.items()}
        channel_ids = {old: writer.register_channel(c.topic, c.message_encoding,
                                                    schema_ids.get(c.schema_id, 0), c.metadata)
                       for old, c in contents.channels.items()}
        for record in contents.metadata:
            if record.name != metadata.ROSBAG2_RECORD:
                writer.add_metadata(record.name, record.metadata)
        for message in contents.messages:
            if message.channel_id in channel_ids:
                writer.add_message(channel_ids[message.channel_id], message.log_time,
                                   message.data, message.publish_time, message.sequence)
        topics = {}
        _count_topics(contents, topics)
        information = metadata.bag_information(
            [_file_entry(Path(name), contents.messages)], list(topics.values()),
            contents.custom)
        writer.add_metadata(metadata.ROSBAG2_RECORD,
                            {'serialized_metadata': metadata.dump(information)})
        writer.finish()
        stream.flush()
        os.fsync(stream.fileno())


def _file_entry(path, messages):
    times = [m.log_time for m in messages]
    start = min(times, default=0)
    return metadata.file_entry(path.name, start, max(times, default=0) - start, len(times))


def _count_topics(contents, topics):
    """Add this file's per-topic message counts to ``topics`` {name: [Topic, count]}."""
    counts = {}
    for message in contents.messages:
        counts[message.channel_id] = counts.get(message.channel_id, 0) + 1
    for channel_id, channel in contents.channels.items():
        schema = contents.schemas.get(channel.schema_id)
        entry = topics.setdefault(channel.topic, [Topic(
            channel.topic, schema.name if schema else '',
            qos.load(channel.metadata.get('offered_qos_profiles', '')),
            channel.metadata.get('topic_type_hash', '')), 0])
        entry[1] += counts.get(channel_id, 0)
