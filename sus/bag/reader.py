"""Reading a bag (a rosbag2 folder of MCAP files, or one .mcap file) without ROS.

Messages come in file order, which is the order the recorder received them in. Deserialising
uses rosbags' Jazzy type store, extended from the bag's own schemas for types it lacks.

A bag folder holding a file of another run (its ``sus`` record's run description differing
from the bag's: another run_id, vehicle, ...) is refused as it is opened, whether
metadata.yaml lists that file or not: its messages would be taken for the bag's. Files
without a run description (rosbag2's) belong to any bag. A folder holding one file under
two names (a link beside its target), which would be read twice, is refused too, and so are
two files holding the same messages (a copy of a file beside it, whole or cut: the same
first message, topic, log time and bytes), a bag holding a file that is no MCAP file at
all, and one whose listed file is there but no regular file (a FIFO, a folder, a link to
/dev/zero).

Read whole, the files are held against metadata.yaml's message counts (the bag's, each
topic's, each file's): a disagreement is damage (sus.bag.errors.InconsistentCounts).
"""

import contextlib
import os
import re
import stat
import sys
from collections import Counter
from dataclasses import dataclass
from pathlib import Path

from mcap.records import Channel, Message, Metadata, Schema

from sus.bag import metadata
from sus.bag.errors import (
    BagError,
    CopiedFile,
    DamagedFile,
    InconsistentCounts,
    NotMcapFile,
    OtherRunFile,
    UnlistedFile,
)
from sus.bag.records import MAGIC, salvage, scan
from sus.text_file import kind_of


@dataclass
class BagMessage:
    """One recorded message: topic, type, times [ns since the epoch] and CDR bytes."""

    topic: str
    type: str
    log_time_ns: int
    publish_time_ns: int
    data: bytes


class Bag:
    """A bag opened for reading.

    Parameters
    ----------
    path : path
        A bag folder (with or without metadata.yaml) or a single ``.mcap`` file.

    Raises
    ------
    NotMcapFile
        For the first file without the MCAP magic (check_files).
    OtherRunFile
        For the first file of the folder of another run than the bag (other_runs).
    CopiedFile
        For the first two files of the folder holding the same messages (copies).
    """

    def __init__(self, path):
        self.path = Path(path)
        self.information = None
        #: Files of the folder that metadata.yaml does not list (sus.bag.errors.UnlistedFile).
        self.unlisted = []
        if self.path.is_file():
            self.files = [self.path]
        elif self.path.is_dir():
            self.files = self._folder_files()
        else:
            raise BagError(f'{self.path}: no such bag (folder or .mcap file)')
        if not self.files:
            raise BagError(f'{self.path}: no .mcap file in the bag')
        check_files(self.files)
        if self.path.is_dir():
            self._refuse_other_runs()
            for earlier, later, first in copies(sorted(self.files, key=_file_index)):
                raise CopiedFile(earlier, later, first)
        self.damage = []
        #: Full ros2msg definition of each type seen so far, by type name.
        self.definitions = {}
        #: {topic: type} of every channel read so far, those without a message included.
        self.topics = {}
        self._schemas = {}
        self._custom = None

    def _folder_files(self):
        found = sorted(self.path.glob('*.mcap'), key=_file_index)
        if not (self.path / metadata.FILE_NAME).is_file():
            return found
        self.information = metadata.read(self.path)
        if self.information.get('storage_identifier') != 'mcap':
            raise BagError(f'{self.path}: storage is '
                           f'{self.information.get("storage_identifier")!r}, not mcap')
        names = metadata.file_names(self.information, self.path)
        files = [self.path / name for name in names]
        # A file there but no regular one (a FIFO, a folder) is check_files' to name.
        missing = [str(f) for f in files if not f.exists()]
        if missing:
            raise BagError(f'{self.path}: metadata.yaml lists missing files: '
                           f'{", ".join(missing)}')
        self.unlisted = [f for f in found if f.name not in names]
        return files + self.unlisted

    def _refuse_other_runs(self):
        """OtherRunFile for the first file of another run: the one repair names. Where that
        is the first file metadata.yaml lists, either may be wrong: both are named."""
        for path, differing in other_runs(self.path, sorted(self.files, key=_file_index),
                                          self.information).items():
            listed = self.information is not None and path not in self.unlisted
            if listed and path == self.files[0]:
                raise self._disagreement(differing)
            raise OtherRunFile(path, differing,
                               self.path / metadata.FILE_NAME if listed else None)

    def _disagreement(self, differing):
        return BagError(f'{self.path / metadata.FILE_NAME} and {self.files[0]} describe '
                        f'different runs (custom_data differing in {", ".join(differing)})')

    @property
    def custom(self):
        """The run description: metadata.yaml custom_data, else the MCAP ``sus`` record.

        BagError where a value does not parse, or where the two disagree (a ``sus``
        record after the first message, which sus never writes: other_runs reads the one
        before it).
        """
        if self._custom is None:
            listed = metadata.decode_custom((self.information or {}).get('custom_data'),
                                            self.path / metadata.FILE_NAME)
            recorded = metadata.decode_custom(
                next((record.metadata for _, record in _safe_scan(self.files[0])
                      if isinstance(record, Metadata)
                      and record.name == metadata.CUSTOM_RECORD), {}), self.files[0])
            differing = differences(recorded, listed)
            if differing:
                raise self._disagreement(differing)
            self._custom = listed or recorded
        return self._custom

    def messages(self, topics=None, tolerate_damage=False):
        """Yield BagMessage of ``topics`` (all if None) over all files, in file order.

        With ``tolerate_damage`` a damaged file yields what precedes the damage, the error
        is added to ``self.damage`` (once) and reading goes on with the next file; otherwise
        the DamagedFile error propagates. A file metadata.yaml does not list is damage too
        (UnlistedFile), read after the listed ones, and so, once every file has been read
        whole, are message counts of metadata.yaml other than theirs (InconsistentCounts).
        """
        wanted = None if topics is None else set(topics)
        counted = {}   # {file name: {topic: messages}} of the files read whole
        for path in self.files:
            try:
                if path in self.unlisted:
                    self._damaged(UnlistedFile(path), tolerate_damage)
                counts = Counter()
                yield from self._file_messages(path, wanted, counts)
                counted[path.name] = counts
            except DamagedFile as error:
                self._damaged(error, tolerate_damage)
        if self.information is not None and len(counted) == len(self.files) \
                and not self.unlisted:
            differing = metadata.count_differences(self.information, counted)
            if differing:
                self._damaged(InconsistentCounts(self.path / metadata.FILE_NAME, differing),
                              tolerate_damage)

    def _damaged(self, error, tolerate_damage):
        if not tolerate_damage:
            raise error
        if str(error) not in map(str, self.damage):
            self.damage.append(error)

    def _file_messages(self, path, wanted, counts):
        """Yield the BagMessages of ``wanted`` in ``path``, counting those of every topic
        into ``counts``."""
        channels, topics = {}, {}
        for _, record in scan(path):
            if isinstance(record, Message):
                if record.channel_id in topics:
                    counts[topics[record.channel_id]] += 1
                channel = channels.get(record.channel_id)
                if channel is not None:
                    yield BagMessage(channel[0], channel[1], record.log_time,
                                     record.publish_time, record.data)
            elif isinstance(record, Schema):
                self._schemas[record.id, path] = record
            elif isinstance(record, Channel):
                channels[record.id] = self._channel(path, record, wanted)
                topics[record.id] = record.topic

    def _channel(self, path, channel, wanted):
        if wanted is not None and channel.topic not in wanted:
            return None
        schema = self._schemas.get((channel.schema_id, path))
        if schema is None:
            raise BagError(f'{path}: channel {channel.topic} refers to unknown schema '
                           f'{channel.schema_id}')
        if channel.message_encoding != 'cdr':
            raise BagError(f'{path}: channel {channel.topic} is {channel.message_encoding!r}, '
                           f'not cdr')
        self.definitions[schema.name] = schema.data.decode()
        self.topics[channel.topic] = schema.name
        return channel.topic, schema.name

    def typestore(self):
        """rosbags type store for ROS 2 Jazzy plus the bag's types it does not know."""
        from rosbags.typesys import Stores, get_types_from_msg, get_typestore

        store = get_typestore(Stores.ROS2_JAZZY)
        for name, text in self.definitions.items():
            if name not in store.fielddefs:
                store.register(get_types_from_msg(text, name))
        return store

    def decoded(self, topics=None, tolerate_damage=False):
        """Yield (BagMessage, message object) like messages(), deserialised with rosbags."""
        store = None
        for message in self.messages(topics, tolerate_damage):
            if store is None or message.type not in store.fielddefs:
                store = self.typestore()
            try:
                decoded = store.deserialize_cdr(message.data, message.type)
            except Exception as error:   # rosbags raises several kinds on bytes out of shape
                raise BagError(f'{self.path}: {message.topic} message at log time '
                               f'{message.log_time_ns} ns cannot be deserialised as '
                               f'{message.type} ({error})') from None
            yield message, decoded


def check_files(paths):
    """BagError for the first of ``paths`` (the MCAP files of a bag) that cannot be read or
    is one of them under another name (a link: it would be read twice); NotMcapFile for the
    first without the MCAP magic (empty, text, another format), nothing in it to read."""
    names = {}
    for path in paths:
        try:
            status = os.stat(path)
            if not stat.S_ISREG(status.st_mode):
                raise BagError(f'{path}: not a regular file (a {kind_of(status.st_mode)})')
            with open(path, 'rb') as stream:
                head = stream.read(len(MAGIC))
        except OSError as error:
            raise BagError(f'{path}: cannot read: {error.strerror}') from None
        first = names.setdefault((status.st_dev, status.st_ino), path)
        if first != path:
            raise BagError(f'{first} and {path} are one file under two names (a link): its '
                           f'messages would be read twice; keep one of the names')
        if head != MAGIC:
            raise NotMcapFile(path)


def copies(paths):
    """[(earlier, later, (topic, log time [ns], bytes))] of each of ``paths`` (MCAP files
    of a bag in their order) whose first message is that of an earlier one: the same topic,
    log time and bytes. Each message of a run is written once, to one file: two files
    starting with the same one are a copy and its original (whole, or cut short), which
    would give every message they share twice."""
    seen, found = {}, []
    for path in paths:
        first = first_message(path)
        if first is not None and seen.setdefault(first, path) != path:
            found.append((seen[first], path, first))
    return found


def first_message(path):
    """(topic, log time [ns], bytes) of the first message of ``path`` whose channel it
    defines, None if it has none readable (or is no MCAP file)."""
    topics = {}
    with contextlib.suppress(DamagedFile), contextlib.closing(salvage(path)) as records:
        for _, record in records:
            if isinstance(record, Channel):
                topics[record.id] = record.topic
            elif isinstance(record, Message) and record.channel_id in topics:
                return topics[record.channel_id], record.log_time, bytes(record.data)
    return None


def other_runs(folder, paths, listed):
    """{path: what differs (differences)} of each of ``paths``, MCAP files of the bag in
    ``folder`` in their order, whose run description is another run's than the bag's: the
    custom_data of ``listed`` (its metadata.yaml mapping, or None), else that of the first
    file that has one (those listed in it, then those named after the folder, first)."""
    names = (listed or {}).get('relative_file_paths')
    names = names if isinstance(names, list) else []
    own = re.compile(rf'{re.escape(folder.name)}_\d+\.mcap')
    described = {path: run_description(path) for path in paths}
    first = sorted(paths, key=lambda p: (p.name not in names, not own.fullmatch(p.name)))
    bag = _decoded((listed or {}).get('custom_data')) or next(
        filter(None, map(described.get, first)), {})
    found = {path: differences(description, bag) for path, description in described.items()}
    return {path: differing for path, differing in found.items() if differing}


def differences(theirs, ours):
    """What differs between the run descriptions ``theirs`` (a file's) and ``ours`` (the
    bag's), key by key, a key only one has included: each key, with both values where they
    are short (a run_id, a mode). None where either is empty: a file without a description
    (rosbag2's) belongs to any bag."""
    if not (theirs and ours):
        return []
    return [_difference(key, theirs, ours) for key in {**ours, **theirs}
            if theirs.get(key) != ours.get(key)]


def _difference(key, theirs, ours):
    """``key``, with both values where they are short (a run_id, a mode)."""
    values = theirs.get(key, '(none)'), ours.get(key, '(none)')
    if any(isinstance(value, (dict, list)) for value in values):
        return key
    return f"{key} {values[0]} (the bag's: {values[1]})"


def run_description(path):
    """The run description in the ``sus`` record of ``path`` (which sus writes before the
    first message), {} if it has none there or is no MCAP file."""
    with contextlib.suppress(DamagedFile), contextlib.closing(salvage(path)) as records:
        for _, record in records:
            if isinstance(record, Message):
                break
            if isinstance(record, Metadata) and record.name == metadata.CUSTOM_RECORD:
                return _decoded(record.metadata)
    return {}


def _decoded(strings):
    """custom_data ``strings`` decoded (sus.bag.metadata.decode_custom), {} where they do
    not decode: a description cut short tells no run from another."""
    try:
        return metadata.decode_custom(strings)
    except BagError:
        return {}


def _file_index(path):
    match = re.search(r'_(\d+)\.mcap$', path.name)
    return (int(match.group(1)) if match else sys.maxsize, path.name)


def _safe_scan(path):
    try:
        yield from scan(path)
    except DamagedFile:
        return
