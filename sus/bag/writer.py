"""Writing a rosbag2 bag with MCAP storage: a folder of ``<name>_<i>.mcap`` and metadata.yaml.

Each file has profile ``ros2``, one ``ros2msg`` schema per type with the nested definitions,
one ``cdr`` channel per topic with ``offered_qos_profiles`` and ``topic_type_hash`` in its
metadata, the ``sus`` metadata record (the run description) at its start and the ``rosbag2``
metadata record (the bag's metadata.yaml content so far) at its end, as rosbag2 does. A
channel is registered at its topic's first message in the file, so that it offers what
metadata.yaml says: rosbags reads only the channels whose QoS is metadata.yaml's.
Chunks are closed every ``flush_period_s`` of log time so that a killed writer loses at most
that much (see sus.bag.repair).
"""

import tempfile
from dataclasses import dataclass, field
from pathlib import Path

from mcap.writer import CompressionType, Writer

from sus import __version__
from sus.bag import metadata, qos, schema
from sus.bag.errors import BagError

LIBRARY = f'sus-{__version__}'
CHUNK_SIZE_BYTES = 256 * 1024


@dataclass
class Topic:
    """A recorded topic: name, type ``pkg/msg/Type``, offered QoS profiles, type hash."""

    name: str
    type: str
    qos: list = field(default_factory=list)
    type_hash: str = ''
    definition: str = ''


@dataclass
class _FileStats:
    path: str
    count: int = 0
    start_ns: int = 0
    end_ns: int = 0


def check_bag_folder(folder):
    """BagError unless ``folder`` can be made into a new bag: it is an empty folder one can
    write in, or it does not exist and its nearest existing parent is a folder one can write
    in. Makes nothing: a run killed before its recorder starts leaves no folder."""
    folder = Path(folder)
    if folder.exists():
        if not folder.is_dir() or any(folder.iterdir()):
            raise BagError(f'{folder}: exists already and is not an empty folder')
        _check_writable(folder, 'cannot write in the bag folder')
        return
    parent = folder.absolute().parent
    while not parent.exists():
        parent = parent.parent
    if not parent.is_dir():
        raise BagError(f'{folder}: cannot make the bag folder: {parent} is not a folder')
    _check_writable(parent, 'cannot make the bag folder')


def _check_writable(folder, failing):
    # An empty folder on a read-only file system, or one its user may not write in, is
    # refused before a run starts rather than by the recorder's first file. An unnamed
    # temporary file (O_TMPFILE) leaves nothing behind, even if this process is killed.
    try:
        tempfile.TemporaryFile(dir=folder).close()
    except OSError as error:
        raise BagError(f'{folder}: {failing}: {error.strerror}') from None


def make_bag_folder(folder):
    """Make the folder of a new bag (an empty one may exist already); returns it as a Path.
    BagError as ``check_bag_folder`` says, or if it cannot be made."""
    folder = Path(folder)
    check_bag_folder(folder)
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as error:
        raise BagError(f'{folder}: cannot make the bag folder: {error.strerror}') from None
    return folder


class BagWriter:
    """A new bag in ``folder`` (which must not exist yet, or be empty).

    Parameters
    ----------
    folder : path
        The bag folder; files are named after its last component.
    custom : dict, optional
        Run description, any YAML-able values (see sus.bag.metadata).
    max_duration_s : float, optional
        Start a new file once a file spans this much log time [s].
    max_size_bytes : int, optional
        Start a new file once a file reaches this size [bytes].
    flush_period_s : float or None
        Close the open chunk after this much log time [s]; None: only by size.
    compression : bool
        zstd chunk compression (rosbag2's MCAP default) or none.
    """

    def __init__(self, folder, custom=None, max_duration_s=None, max_size_bytes=None,
                 flush_period_s=0.5, compression=True):
        self.folder = make_bag_folder(folder)
        self.custom = metadata.encode_custom(custom or {})
        self.max_duration_ns = None if max_duration_s is None else int(max_duration_s * 1e9)
        self.max_size_bytes = max_size_bytes
        self.flush_period_ns = None if flush_period_s is None else int(flush_period_s * 1e9)
        self.compression = CompressionType.ZSTD if compression else CompressionType.NONE
        self.topics = []
        self.counts = []
        self.files = []
        self._stream = None
        self._mcap = None
        self._channels = {}   # {topic handle: its channel in the open file}
        self._last_flush_ns = None
        try:
            self._open_file()
        except OSError as error:
            raise BagError(f'{self.folder}: cannot write the bag: {error.strerror}') from None

    # -- topics and messages -------------------------------------------------------------

    def add_topic(self, name, type_name, qos_profiles=None, type_hash=None):
        """Register a topic; returns the handle to pass to write().

        The definition and (by default) the hash come from the installed interface files.
        """
        if any(t.name == name for t in self.topics):
            raise BagError(f'{self.folder}: topic {name} added twice')
        topic = Topic(name, type_name, list(qos_profiles or [qos.profile()]),
                      schema.type_hash(type_name) if type_hash is None else type_hash,
                      schema.message_definition(type_name))
        self.topics.append(topic)
        self.counts.append(0)
        return len(self.topics) - 1

    def offered(self, handle, qos_profiles):
        """The profiles the publishers of topic ``handle`` offer, learnt after it was added
        (a recorder that subscribed before they came): metadata.yaml, the rosbag2 record and
        the channels say them from now on. A channel already used in the open file is
        followed by a new one; the messages before it stay on the old one, which rosbags,
        matching channels with metadata.yaml, does not read."""
        if list(qos_profiles) != self.topics[handle].qos:
            self.topics[handle].qos = list(qos_profiles)
            self._channels.pop(handle, None)

    def write(self, handle, log_time_ns, data, publish_time_ns=None, sequence=0):
        """Append one serialized (CDR) message of topic ``handle`` received at ``log_time_ns``."""
        current = self.files[-1]
        if current.count and self._should_split(current, log_time_ns):
            self._split()
            current = self.files[-1]
        self._mcap.add_message(self._channel(handle), log_time_ns, data,
                               log_time_ns if publish_time_ns is None else publish_time_ns,
                               sequence)
        if not current.count:
            current.start_ns = current.end_ns = log_time_ns
        current.count += 1
        current.start_ns = min(current.start_ns, log_time_ns)
        current.end_ns = max(current.end_ns, log_time_ns)
        self.counts[handle] += 1
        if self.flush_period_ns is not None:
            if self._last_flush_ns is None:
                self._last_flush_ns = log_time_ns
            elif log_time_ns - self._last_flush_ns >= self.flush_period_ns:
                self._mcap.flush()
                self._last_flush_ns = log_time_ns

    def close(self):
        """Finish the open file and write metadata.yaml; the bag is then complete."""
        if self._mcap is None:
            return
        self._finish_file()
        metadata.write(self.folder, self.information())

    def information(self):
        """metadata.yaml content (rosbag2_bagfile_information) of what was written so far."""
        files = [metadata.file_entry(f.path, f.start_ns, f.end_ns - f.start_ns, f.count)
                 for f in self.files]
        return metadata.bag_information(files, list(zip(self.topics, self.counts, strict=True)),
                                        self.custom)

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
        return False

    # -- files ---------------------------------------------------------------------------

    def _should_split(self, current, log_time_ns):
        if self.max_duration_ns is not None and log_time_ns - current.start_ns >= \
                self.max_duration_ns:
            return True
        return self.max_size_bytes is not None and self._stream.tell() >= self.max_size_bytes

    def _split(self):
        self._finish_file()
        # A metadata.yaml after each split keeps the finished files listed if we are killed.
        metadata.write(self.folder, self.information())
        self._open_file()

    def _open_file(self):
        name = f'{self.folder.name}_{len(self.files)}.mcap'
        self._stream = open(self.folder / name, 'wb')
        self._mcap = Writer(self._stream, chunk_size=CHUNK_SIZE_BYTES,
                            compression=self.compression)
        self._mcap.start(profile='ros2', library=LIBRARY)
        if self.custom:
            self._mcap.add_metadata(metadata.CUSTOM_RECORD, self.custom)
        self._schemas = {}
        self._channels = {}
        self.files.append(_FileStats(name))
        self._last_flush_ns = None

    def _finish_file(self):
        for handle in range(len(self.topics)):   # a topic without a message is listed too
            self._channel(handle)
        self._mcap.add_metadata(metadata.ROSBAG2_RECORD, {
            'serialized_metadata': metadata.dump(self.information())})
        self._mcap.finish()
        self._stream.close()
        self._mcap = None

    def _channel(self, handle):
        """The channel of topic ``handle`` in the open file, registered at its first use."""
        channel = self._channels.get(handle)
        if channel is None:
            channel = self._channels[handle] = self._register(self.topics[handle])
        return channel

    def _register(self, topic):
        schema_id = self._schemas.get(topic.type)
        if schema_id is None:
            schema_id = self._mcap.register_schema(topic.type, 'ros2msg',
                                                   topic.definition.encode())
            self._schemas[topic.type] = schema_id
        channel_metadata = {'offered_qos_profiles': qos.dump(topic.qos)}
        if topic.type_hash:
            channel_metadata['topic_type_hash'] = topic.type_hash
        return self._mcap.register_channel(topic.name, 'cdr', schema_id, channel_metadata)
