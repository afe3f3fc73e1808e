"""What the plant node sends and receives, kept allocation-free for its 1 kHz loop: the
messages of its state as CDR frames (sus.cdr), made once and refilled each step (the IMU and
odometry in REP 103 axes), and the road samples it holds, by step (docs/topics.md).
"""

import math

import numpy as np
from builtin_interfaces.msg import Time

from sus.cdr import clock_frame, imu_frame, joint_state_frame, odometry_frame
from sus.topics import BODY_FRAME, CORNER_NAMES, NS_PER_S, ODOMETRY_FRAME, stamp_to_ns
from sus_plant import N_CORNERS
from sus_plant.params import STANDARD_GRAVITY_M_PER_S2

ROAD_SLOTS = 256   # road samples kept; the road runs at most this far ahead


class StateMessages:
    """The messages the plant publishes, all stamped together by ``set_stamp``.

    ``suspension``, ``body``, ``wheel`` (JointState), ``imu``, ``odometry`` and ``clock`` carry
    the state; ``applied`` (JointState) the currents stepped with and, in its frame_id, whose
    they are (``set_applied``). ``stamp`` (a builtin_interfaces Time) is the same stamp for
    the plant's other messages (diagnostics, sensors).
    """

    def __init__(self):
        self.stamp = Time()
        self.suspension = joint_state_frame(CORNER_NAMES)
        self.body = joint_state_frame(CORNER_NAMES)
        self.wheel = joint_state_frame(CORNER_NAMES)
        self.imu = imu_frame(BODY_FRAME)
        self.odometry = odometry_frame(ODOMETRY_FRAME, BODY_FRAME)
        self.clock = clock_frame()
        self.applied = joint_state_frame(CORNER_NAMES, fields=('position',))
        self.applied_source = ''
        self.deflection, self.deflection_rate, self.damper_force = _fields(self.suspension)
        self.corner_position, self.corner_velocity, self.corner_acceleration = \
            _fields(self.body)
        self.wheel_position, self.wheel_velocity, self.tyre_force = _fields(self.wheel)
        self._stamped = [self.suspension, self.body, self.wheel, self.imu, self.odometry,
                         self.clock, self.applied]

    def set_stamp(self, ns):
        """Stamp every message ``ns`` [ns]."""
        self.stamp.sec, self.stamp.nanosec = divmod(ns, NS_PER_S)
        for frame in self._stamped:
            frame.set_stamp(ns)

    def set_applied(self, current, source):
        """The currents stepped with and whose they are: a controller's name or fail_safe."""
        if source != self.applied_source:
            # A new text changes the layout: a new frame, at a handover only.
            self._stamped.remove(self.applied)
            self.applied = joint_state_frame(CORNER_NAMES, source, fields=('position',))
            self.applied.set_stamp(stamp_to_ns(self.stamp))
            self._stamped.append(self.applied)
            self.applied_source = source
        self.applied.views['position'][:] = current

    def fill(self, out):
        """Fill the messages of the plant's outputs ``out`` (sus_plant Outputs)."""
        self.deflection[:] = out.deflection
        self.deflection_rate[:] = out.deflection_rate
        self.damper_force[:] = out.damper_force
        self.corner_position[:] = out.corner_position
        self.corner_velocity[:] = out.corner_velocity
        self.corner_acceleration[:] = out.corner_acceleration
        self.wheel_position[:] = out.wheel_position
        self.wheel_velocity[:] = out.wheel_velocity
        self.tyre_force[:] = out.tyre_force

        # REP 103 body axes (x forward, y left, z up): the core's pitch theta is nose-up,
        # a rotation about +y is nose-down, so pitch = -theta; roll phi (left up) is +x.
        heave, theta, phi = out.body_position.tolist()
        heave_rate, theta_rate, phi_rate = out.body_velocity.tolist()
        pitch, pitch_rate = -theta, -theta_rate
        cos_roll, sin_roll = math.cos(phi), math.sin(phi)
        cos_pitch, sin_pitch = math.cos(pitch), math.sin(pitch)
        # The world's up axis seen in the body frame (yaw is 0).
        up_x, up_y, up_z = -sin_pitch, cos_pitch * sin_roll, cos_pitch * cos_roll
        # Body rates from the Euler rates (ZYX, yaw 0).
        rate_x, rate_y, rate_z = phi_rate, cos_roll * pitch_rate, -sin_roll * pitch_rate
        half_cr, half_sr = math.cos(phi / 2.0), math.sin(phi / 2.0)
        half_cp, half_sp = math.cos(pitch / 2.0), math.sin(pitch / 2.0)
        # (x, y, z, w), the order of geometry_msgs/Quaternion.
        orientation = (half_sr * half_cp, half_cr * half_sp, -half_sr * half_sp,
                       half_cr * half_cp)

        # Accelerometers measure specific force: heave acceleration plus gravity, up.
        specific_force = float(out.body_acceleration[0]) + STANDARD_GRAVITY_M_PER_S2
        imu = self.imu.views
        imu['orientation'][:] = orientation
        imu['angular_velocity'][:] = (rate_x, rate_y, rate_z)
        imu['linear_acceleration'][:] = (specific_force * up_x, specific_force * up_y,
                                         specific_force * up_z)
        odometry = self.odometry.views
        odometry['position'][2] = heave
        odometry['orientation'][:] = orientation
        odometry['linear'][:] = (heave_rate * up_x, heave_rate * up_y, heave_rate * up_z)
        odometry['angular'][:] = (rate_x, rate_y, rate_z)


class RoadSamples:
    """The road samples received, by step; ``now`` holds the one stepped towards."""

    def __init__(self, step_ns):
        self.step_ns = step_ns
        self.heights = np.zeros((ROAD_SLOTS, N_CORNERS))
        self.steps = np.full(ROAD_SLOTS, -1, dtype=np.int64)
        self.now = np.zeros(N_CORNERS)

    def offer(self, stamp_ns, names, heights):
        """Keep a sample; False (dropped) if its stamp is not a step time, its names are not
        the corners in order or a height is not finite."""
        k, offset = divmod(stamp_ns, self.step_ns)
        if (offset or names != CORNER_NAMES or len(heights) != N_CORNERS
                or not all(map(math.isfinite, heights))):
            return False
        slot = k % ROAD_SLOTS
        self.heights[slot] = heights
        self.steps[slot] = k
        return True

    def has(self, k):
        return self.steps[k % ROAD_SLOTS] == k

    def advance(self, k):
        """Make the sample at step ``k`` the one stepped towards; False if it is missing (the
        last one is held)."""
        slot = k % ROAD_SLOTS
        if self.steps[slot] != k:
            return False
        self.now[:] = self.heights[slot]
        return True


def _fields(joint_state):
    views = joint_state.views
    return views['position'], views['velocity'], views['effort']
