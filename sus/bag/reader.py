"""Reading a bag (a rosbag2 folder of MCAP files, or one .mcap file) without ROS.

Messages come in file order, which is the order the recorder received them in. Deserialising
uses rosbags' Jazzy type store, extended from the bag's own schemas for types it lacks.
"""

import re
import sys
from dataclasses import dataclass
from pathlib import Path

from mcap.records import Channel, Message, Metadata, Schema

from sus.bag import metadata
from sus.bag.errors import BagError, DamagedFile, UnlistedFile
from sus.bag.records import scan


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
        missing = [str(f) for f in files if not f.is_file()]
        if missing:
            raise BagError(f'{self.path}: metadata.yaml lists missing files: '
                           f'{", ".join(missing)}')
        self.unlisted = [f for f in found if f.name not in names]
        return files + self.unlisted

    @property
    def custom(self):
        """The run description: metadata.yaml custom_data, else the MCAP ``sus`` record.

        BagError where a value does not parse, or where the two disagree.
        """
        if self._custom is None:
            listed = metadata.decode_custom((self.information or {}).get('custom_data'),
                                            self.path / metadata.FILE_NAME)
            recorded = metadata.decode_custom(
                next((record.metadata for _, record in _safe_scan(self.files[0])
                      if isinstance(record, Metadata)
                      and record.name == metadata.CUSTOM_RECORD), {}), self.files[0])
            differing = [key for key in {**listed, **recorded}
                         if listed.get(key) != recorded.get(key)]
            if listed and recorded and differing:
                raise BagError(f'{self.path / metadata.FILE_NAME} and {self.files[0]} describe '
                               f'different runs (custom_data {", ".join(differing)})')
            self._custom = listed or recorded
        return self._custom

    def messages(self, topics=None, tolerate_damage=False):
        """Yield BagMessage of ``topics`` (all if None) over all files, in file order.

        With ``tolerate_damage`` a damaged file yields what precedes the damage, the error
        is added to ``self.damage`` (once) and reading goes on with the next file; otherwise
        the DamagedFile error propagates. A file metadata.yaml does not list is damage too
        (UnlistedFile), read after the listed ones.
        """
        wanted = None if topics is None else set(topics)
        for path in self.files:
            try:
                if path in self.unlisted:
                    self._damaged(UnlistedFile(path), tolerate_damage)
                yield from self._file_messages(path, wanted)
            except DamagedFile as error:
                self._damaged(error, tolerate_damage)

    def _damaged(self, error, tolerate_damage):
        if not tolerate_damage:
            raise error
        if str(error) not in map(str, self.damage):
            self.damage.append(error)

    def _file_messages(self, path, wanted):
        channels = {}
        for _, record in scan(path):
            if isinstance(record, Message):
                channel = channels.get(record.channel_id)
                if channel is not None:
                    yield BagMessage(channel[0], channel[1], record.log_time,
                                     record.publish_time, record.data)
            elif isinstance(record, Schema):
                self._schemas[record.id, path] = record
            elif isinstance(record, Channel):
                channels[record.id] = self._channel(path, record, wanted)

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


def _file_index(path):
    match = re.search(r'_(\d+)\.mcap$', path.name)
    return (int(match.group(1)) if match else sys.maxsize, path.name)


def _safe_scan(path):
    try:
        yield from scan(path)
    except DamagedFile:
        return
