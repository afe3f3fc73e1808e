"""CDR bytes (XCDR1, little-endian, as rmw_fastrtps serialises) of the messages the plant
sends each step, written in place: a ``Frame`` holds one message's bytes, with numpy views
on its numbers, so that a 1 kHz loop refills and publishes it (``Publisher.publish`` takes
bytes) with no message object to convert. Its text (frame ids, joint names) is fixed when
it is made. Also: the header stamp read straight from any stamped message's bytes, and
``JointStateReader``, which reads the JointStates a loop takes each step (commands, road
samples) from their bytes where their names are the expected ones.
"""

import struct
from typing import NamedTuple

import numpy as np

from sus.topics import NS_PER_S

ENCAPSULATION = b'\x00\x01\x00\x00'   # CDR, little-endian, no options
_ORIGIN = len(ENCAPSULATION)          # alignment counts from after the encapsulation
_STAMP = struct.Struct('<iI')
#: The fewest bytes a message that leads with a stamp takes: the encapsulation and the stamp.
STAMPED_SIZE = _ORIGIN + _STAMP.size
_COUNT = struct.Struct('<I')
# By the encapsulation's byte 1: 1 little-endian, 0 big-endian.
_STAMP_BY_ENDIANNESS = {1: _STAMP, 0: struct.Struct('>iI')}


def header_stamp_ns(data):
    """Stamp [ns] of a CDR message that starts with one (sus.bag.schema.starts_with_stamp)."""
    sec, nanosec = _STAMP_BY_ENDIANNESS[data[1] & 1].unpack_from(data, _ORIGIN)
    return sec * NS_PER_S + nanosec


class Frame:
    """One message's CDR bytes: a stamp first, then ``fields`` in the message's order.

    Each field is a tuple: ``('string', text)``, ``('strings', texts)`` (a sequence),
    ``('doubles', name, n)`` (an array of n float64) or ``('sequence', name, n)`` (a
    sequence of n float64). Each named one is a writable float64 view, ``frame.views[name]``.
    """

    def __init__(self, *fields):
        writer = _Writer()
        writer.put(bytes(8))   # the stamp: sec, nanosec
        offsets = {}
        for kind, *what in fields:
            if kind == 'string':
                writer.string(what[0])
            elif kind == 'strings':
                writer.count(len(what[0]))
                for text in what[0]:
                    writer.string(text)
            elif kind in ('doubles', 'sequence'):
                name, n = what
                if kind == 'sequence':
                    writer.count(n)
                if n:
                    writer.align(8)   # as Fast CDR does: an empty sequence is not aligned
                offsets[name] = (writer.size, n)
                writer.put(bytes(8 * n))
            else:
                raise ValueError(f'unknown field kind {kind!r}')
        self.buffer = bytearray(writer.data)
        self.views = {name: np.frombuffer(self.buffer, '<f8', n, offset)
                      for name, (offset, n) in offsets.items()}

    def set_stamp(self, ns):
        """Stamp the message ``ns`` [ns]."""
        _STAMP.pack_into(self.buffer, _ORIGIN, *divmod(ns, NS_PER_S))

    def data(self):
        """The message's bytes as they are now."""
        return bytes(self.buffer)


def joint_state_frame(names, frame_id='', fields=('position', 'velocity', 'effort')):
    """A sensor_msgs/JointState over ``names``, each of ``fields`` holding one value per
    name (the others empty)."""
    return Frame(('string', frame_id), ('strings', names),
                 *(('sequence', field, len(names) if field in fields else 0)
                   for field in ('position', 'velocity', 'effort')))


def clock_frame():
    """A rosgraph_msgs/Clock: its stamp alone."""
    return Frame()


def imu_frame(frame_id):
    """A sensor_msgs/Imu with views orientation (x, y, z, w), angular_velocity and
    linear_acceleration; covariances zero (unknown)."""
    return Frame(('string', frame_id), ('doubles', 'orientation', 4),
                 ('doubles', 'orientation_covariance', 9), ('doubles', 'angular_velocity', 3),
                 ('doubles', 'angular_velocity_covariance', 9),
                 ('doubles', 'linear_acceleration', 3),
                 ('doubles', 'linear_acceleration_covariance', 9))


def odometry_frame(frame_id, child_frame_id):
    """A nav_msgs/Odometry with views position, orientation (x, y, z, w), linear and
    angular (the twist); covariances zero."""
    return Frame(('string', frame_id), ('string', child_frame_id),
                 ('doubles', 'position', 3), ('doubles', 'orientation', 4),
                 ('doubles', 'pose_covariance', 36), ('doubles', 'linear', 3),
                 ('doubles', 'angular', 3), ('doubles', 'twist_covariance', 36))


class JointStateReader:
    """Reads sensor_msgs/JointState CDR bytes (little-endian) whose names are ``names``, in
    that order, and whose position, velocity and effort each hold one value per name or
    none: ``read(data)`` gives (stamp [ns], frame_id, position, velocity, effort), the
    arrays read-only float64 views on ``data`` (empty where the message's are), or None
    where the bytes are anything else (other names, lengths, encodings, or not a whole
    message): the caller then takes them as rclpy does, which says what is wrong.

    The names are compared as bytes, not decoded: a message converted by rclpy cost the
    plant some 35 us, most of a step's conversions.
    """

    def __init__(self, names):
        # The names' bytes from a 4-aligned start, as (offset, bytes) pieces: the padding
        # between them is left out, as rclpy leaves it unwritten (it holds anything).
        writer = _Writer()
        writer.count(len(names))
        self.pieces = [(0, bytes(writer.data[_ORIGIN:]))]
        for name in names:
            writer.align(4)
            start = writer.size
            writer.string(name)
            self.pieces.append((start - _ORIGIN, bytes(writer.data[start:])))
        self.names_size = writer.size - _ORIGIN
        self.n = len(names)
        self._frame_id = (b'', '')   # the last frame_id read, as bytes and text
        # The last message read: one laid out alike (a writer's next) is read from its
        # stamp and arrays alone, a third of the time.
        self._layout = None

    def read(self, data):
        layout = self._layout
        if layout is not None and len(data) == layout.size:
            for start, piece in layout.fixed:
                if not data.startswith(piece, start):   # no copy made
                    break
            else:
                sec, nanosec = _STAMP.unpack_from(data, _ORIGIN)
                (n0, at0), (n1, at1), (n2, at2) = layout.arrays
                return (sec * NS_PER_S + nanosec, layout.frame_id, _doubles(data, n0, at0),
                        _doubles(data, n1, at1), _doubles(data, n2, at2))
        return self._parse(data)

    def _parse(self, data):
        size = len(data)
        if size < _ORIGIN + 12 or data[:2] != ENCAPSULATION[:2]:
            return None
        sec, nanosec = _STAMP.unpack_from(data, _ORIGIN)
        (length,) = _COUNT.unpack_from(data, _ORIGIN + 8)
        start = _ORIGIN + 12
        end = start + length
        if length == 0 or end > size or data[end - 1] != 0:
            return None
        raw = data[start:end - 1]
        if raw != self._frame_id[0]:
            try:
                self._frame_id = (raw, raw.decode())
            except UnicodeDecodeError:
                return None
        at = _ORIGIN + (end - _ORIGIN + 3) // 4 * 4
        for offset, piece in self.pieces:
            if data[at + offset:at + offset + len(piece)] != piece:
                return None
        at += self.names_size
        arrays = []
        for _ in range(3):
            at = _ORIGIN + (at - _ORIGIN + 3) // 4 * 4
            if at + 4 > size:
                return None
            (count,) = _COUNT.unpack_from(data, at)
            at += 4
            if count not in (0, self.n):
                return None
            if count:
                at = _ORIGIN + (at - _ORIGIN + 7) // 8 * 8
                if at + 8 * count > size:
                    return None
            arrays.append((count, at))
            at += 8 * count
        self._layout = _Layout.of(data, self._frame_id[1], arrays)
        return (sec * NS_PER_S + nanosec, self._frame_id[1],
                *[_doubles(data, count, at) for count, at in arrays])


_EMPTY = np.empty(0)
_EMPTY.flags.writeable = False


def _doubles(data, count, at):
    """A read-only view of ``count`` float64 of ``data`` from ``at``."""
    return np.frombuffer(data, '<f8', count, at) if count else _EMPTY


class _Layout(NamedTuple):
    """Where a JointState's numbers lie in its bytes. Every other byte (the text, the
    counts, the padding) decides the layout alone: a message of the same size whose other
    bytes are the same has the same layout."""

    size: int
    fixed: list       # [(start, bytes)]: the bytes but the stamp's and the arrays'
    frame_id: str
    arrays: list      # [(count, offset)] of position, velocity, effort

    @classmethod
    def of(cls, data, frame_id, arrays):
        varying = [(_ORIGIN, _ORIGIN + 8)] + [(at, at + 8 * count) for count, at in arrays
                                              if count]
        fixed, start = [], 0
        for begin, end in varying:
            if begin > start:
                fixed.append((start, data[start:begin]))
            start = end
        if start < len(data):
            fixed.append((start, data[start:]))
        return cls(len(data), fixed, frame_id, arrays)


class _Writer:
    def __init__(self):
        self.data = bytearray(ENCAPSULATION)

    @property
    def size(self):
        return len(self.data)

    def align(self, n):
        self.data += bytes(-(len(self.data) - _ORIGIN) % n)

    def put(self, data):
        self.data += data

    def count(self, n):
        self.align(4)
        self.data += struct.pack('<I', n)

    def string(self, text):
        encoded = text.encode()
        if b'\x00' in encoded:
            raise ValueError(f'a CDR string cannot hold a NUL: {text!r}')
        self.count(len(encoded) + 1)
        self.data += encoded + b'\x00'
