"""sus.cdr against rclpy's own serialisation, over random messages."""

import numpy as np
import pytest
from nav_msgs.msg import Odometry
from rclpy.serialization import deserialize_message, serialize_message
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import Imu, JointState

from sus import cdr

FIELDS = ('position', 'velocity', 'effort')
TEXTS = ('', 'a', 'fl', 'rear_right', 'stoß', 'corner_with_a_much_longer_name', 'tl')


def random_text(rng):
    return str(rng.choice(TEXTS))


def random_stamp(rng):
    return int(rng.integers(0, 2**31)) * 1_000_000_000 + int(rng.integers(0, 10**9))


def same_as_rclpy(frame, message):
    """``frame``'s bytes read back as ``message`` with rclpy, and equal to rclpy's bytes but
    where ours pad (rclpy leaves padding unwritten, and adds some slack at the end)."""
    ours, theirs = frame.data(), serialize_message(message)
    assert deserialize_message(ours, type(message)) == message
    assert len(ours) <= len(theirs)
    differing = [k for k in range(len(ours)) if ours[k] != theirs[k]]
    assert all(ours[k] == 0 for k in differing), differing


def stamp_message(message, ns):
    message.header.stamp.sec, message.header.stamp.nanosec = divmod(ns, 1_000_000_000)


@pytest.mark.parametrize('seed', range(40))
def test_a_joint_state_frame_is_what_rclpy_serialises(seed):
    rng = np.random.default_rng(seed)
    names = [random_text(rng) for _ in range(rng.integers(0, 10))]
    fields = [f for f in FIELDS if rng.random() < 0.6]
    frame_id = random_text(rng)
    frame = cdr.joint_state_frame(names, frame_id, fields)
    message = JointState(name=names)
    message.header.frame_id = frame_id
    ns = random_stamp(rng)
    frame.set_stamp(ns)
    stamp_message(message, ns)
    for field in fields:
        values = rng.normal(size=len(names)) * 10.0 ** rng.integers(-6, 6)
        frame.views[field][:] = values
        setattr(message, field, values.tolist())
    assert set(frame.views) == set(FIELDS)
    same_as_rclpy(frame, message)
    assert cdr.header_stamp_ns(frame.data()) == ns


@pytest.mark.parametrize('seed', range(10))
def test_imu_odometry_and_clock_frames_are_what_rclpy_serialises(seed):
    rng = np.random.default_rng(100 + seed)
    ns = random_stamp(rng)
    frame_id, child = random_text(rng), random_text(rng)

    imu, imu_message = cdr.imu_frame(frame_id), Imu()
    imu_message.header.frame_id = frame_id
    stamp_message(imu_message, ns)
    imu.set_stamp(ns)
    x, y, z, w = rng.normal(size=4)
    imu.views['orientation'][:] = (x, y, z, w)
    imu_message.orientation.x, imu_message.orientation.y = x, y
    imu_message.orientation.z, imu_message.orientation.w = z, w
    for name in ('angular_velocity', 'linear_acceleration'):
        vector = rng.normal(size=3)
        imu.views[name][:] = vector
        getattr(imu_message, name).x, getattr(imu_message, name).y, \
            getattr(imu_message, name).z = vector
    same_as_rclpy(imu, imu_message)

    odometry, odometry_message = cdr.odometry_frame(frame_id, child), Odometry()
    odometry_message.header.frame_id, odometry_message.child_frame_id = frame_id, child
    stamp_message(odometry_message, ns)
    odometry.set_stamp(ns)
    pose, twist = odometry_message.pose.pose, odometry_message.twist.twist
    for view, target, names in (('position', pose.position, 'xyz'),
                                ('orientation', pose.orientation, 'xyzw'),
                                ('linear', twist.linear, 'xyz'),
                                ('angular', twist.angular, 'xyz')):
        values = rng.normal(size=len(names))
        odometry.views[view][:] = values
        for name, value in zip(names, values, strict=True):
            setattr(target, name, value)
    same_as_rclpy(odometry, odometry_message)

    clock, clock_message = cdr.clock_frame(), Clock()
    clock.set_stamp(ns)
    clock_message.clock.sec, clock_message.clock.nanosec = divmod(ns, 1_000_000_000)
    assert clock.data() == serialize_message(clock_message)


def test_refilling_a_frame_changes_its_bytes_in_place():
    frame = cdr.joint_state_frame(['a', 'b'], fields=('position',))
    view = frame.views['position']
    view[:] = (1.0, 2.0)
    first = frame.data()
    view[1] = 3.0
    frame.set_stamp(7)
    assert deserialize_message(first, JointState).position.tolist() == [1.0, 2.0]
    second = deserialize_message(frame.data(), JointState)
    assert second.position.tolist() == [1.0, 3.0] and second.header.stamp.nanosec == 7


def test_a_text_cdr_cannot_hold_is_refused():
    with pytest.raises(ValueError, match="cannot hold a NUL: 'a\\\\x00b'"):
        cdr.joint_state_frame(['a\x00b'])


CORNERS8 = [f'c{i}' for i in range(8)]


def random_joint_state(rng, names):
    message = JointState(name=list(names))
    message.header.frame_id = random_text(rng)
    stamp_message(message, random_stamp(rng))
    for field in FIELDS:
        if rng.random() < 0.6:
            values = rng.normal(size=len(names)) * 10.0 ** rng.integers(-6, 6)
            setattr(message, field, values.tolist())
    return message


@pytest.mark.parametrize('seed', range(40))
def test_the_reader_reads_what_rclpy_serialises(seed):
    rng = np.random.default_rng(seed)
    reader = cdr.JointStateReader(CORNERS8)
    message = random_joint_state(rng, CORNERS8)
    stamp_ns, frame_id, *arrays = reader.read(serialize_message(message))
    assert stamp_ns == message.header.stamp.sec * 1_000_000_000 + message.header.stamp.nanosec
    assert frame_id == message.header.frame_id
    for field, array in zip(FIELDS, arrays, strict=True):
        assert array.tolist() == list(getattr(message, field))   # bit for bit
        assert not array.flags.writeable


def assert_read_as_rclpy_reads(read, data):
    message = deserialize_message(data, JointState)
    stamp_ns, frame_id, *arrays = read
    assert stamp_ns == message.header.stamp.sec * 1_000_000_000 + message.header.stamp.nanosec
    assert frame_id == message.header.frame_id
    for field, array in zip(FIELDS, arrays, strict=True):
        assert array.tolist() == list(getattr(message, field))


@pytest.mark.parametrize('seed', range(10))
def test_a_writers_next_messages_are_read_as_the_first(seed):
    """The messages of one writer, laid out alike, are read from their stamp and arrays;
    one laid out otherwise at the same size (other names, another frame id) is parsed
    again (test_the_reader_never_misreads_cut_or_flipped_bytes flips every other byte)."""
    rng = np.random.default_rng(seed)
    reader = cdr.JointStateReader(CORNERS8)
    first = random_joint_state(rng, CORNERS8)
    first.header.frame_id = 'frame'
    for _ in range(20):
        stamp_message(first, random_stamp(rng))
        for field in FIELDS:
            if len(getattr(first, field)):
                setattr(first, field, rng.normal(size=8).tolist())
        data = serialize_message(first)
        assert_read_as_rclpy_reads(reader.read(data), data)
    data = serialize_message(first)
    swapped = JointState(header=first.header, name=CORNERS8[1::-1] + CORNERS8[2:],
                         position=first.position, velocity=first.velocity, effort=first.effort)
    assert reader.read(serialize_message(swapped)) is None
    other_frame = bytearray(data)
    other_frame[16] ^= 1   # the frame id's first character: 'frame' -> 'grame'
    read = reader.read(bytes(other_frame))
    assert_read_as_rclpy_reads(read, bytes(other_frame))
    assert_read_as_rclpy_reads(reader.read(data), data)


@pytest.mark.parametrize('seed', range(20))
def test_the_reader_leaves_other_layouts_to_rclpy(seed):
    rng = np.random.default_rng(seed)
    reader = cdr.JointStateReader(CORNERS8)
    other_names = random_joint_state(rng, CORNERS8[::-1])
    short = random_joint_state(rng, CORNERS8)
    short.position = [1.0] * 3
    for message in (other_names, short, random_joint_state(rng, CORNERS8[:7])):
        assert reader.read(serialize_message(message)) is None
    big_endian = bytearray(serialize_message(random_joint_state(rng, CORNERS8)))
    big_endian[1] = 0
    assert reader.read(bytes(big_endian)) is None


@pytest.mark.parametrize('seed', range(10))
def test_the_reader_never_misreads_cut_or_flipped_bytes(seed):
    """Every prefix and a thousand flipped bytes of a message: the reader gives None, or
    what rclpy reads of the same bytes; it never raises."""
    rng = np.random.default_rng(seed)
    reader = cdr.JointStateReader(CORNERS8)
    data = serialize_message(random_joint_state(rng, CORNERS8))
    damaged = [data[:cut] for cut in range(len(data))]
    for _ in range(1000):
        flipped = bytearray(data)
        flipped[rng.integers(len(data))] ^= 1 << int(rng.integers(8))
        damaged.append(bytes(flipped))
    for bytes_ in damaged:
        read = reader.read(bytes_)
        if read is None:
            continue
        message = deserialize_message(bytes_, JointState)
        stamp_ns, frame_id, *arrays = read
        assert list(message.name) == CORNERS8 and frame_id == message.header.frame_id
        assert stamp_ns == message.header.stamp.sec * 1_000_000_000 + message.header.stamp.nanosec
        for field, array in zip(FIELDS, arrays, strict=True):
            np.testing.assert_array_equal(array, np.array(getattr(message, field)))
