"""What the plant node sends and receives, kept allocation-free for its 1 kHz loop: the
messages of its state, made once and refilled each step (the IMU and odometry in REP 103
axes), and the road samples it holds, by step (docs/topics.md).
"""

import math

import numpy as np
from builtin_interfaces.msg import Time
from nav_msgs.msg import Odometry
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import Imu

from sus.nodes.interface import corner_message
from sus.topics import BODY_FRAME, CORNER_NAMES, ODOMETRY_FRAME
from sus_plant import N_CORNERS
from sus_plant.params import STANDARD_GRAVITY_M_PER_S2

ROAD_SLOTS = 256   # road samples kept; the road runs at most this far ahead


class StateMessages:
    """The messages the plant publishes, sharing one header stamp: assigning ``stamp``
    (set_stamp) restamps them all.

    ``suspension``, ``body``, ``wheel`` (JointState), ``imu``, ``odometry`` and ``clock`` carry
    the state; ``applied`` the currents stepped with, written through ``applied_current``.
    """

    def __init__(self):
        self.stamp = Time()
        self.suspension, self.deflection, self.deflection_rate, self.damper_force = \
            corner_message('position', 'velocity', 'effort')
        self.body, self.corner_position, self.corner_velocity, self.corner_acceleration = \
            corner_message('position', 'velocity', 'effort')
        self.wheel, self.wheel_position, self.wheel_velocity, self.tyre_force = \
            corner_message('position', 'velocity', 'effort')
        self.applied, self.applied_current = corner_message('position')
        self.imu = Imu()
        self.imu.header.frame_id = BODY_FRAME
        self.odometry = Odometry()
        self.odometry.header.frame_id = ODOMETRY_FRAME
        self.odometry.child_frame_id = BODY_FRAME
        self.clock = Clock()
        for message in (self.suspension, self.body, self.wheel, self.applied, self.imu,
                        self.odometry):
            message.header.stamp = self.stamp
        self.clock.clock = self.stamp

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
        qw, qx, qy, qz = half_cr * half_cp, half_sr * half_cp, half_cr * half_sp, \
            -half_sr * half_sp

        # Accelerometers measure specific force: heave acceleration plus gravity, up.
        specific_force = float(out.body_acceleration[0]) + STANDARD_GRAVITY_M_PER_S2
        imu = self.imu
        _set_quaternion(imu.orientation, qw, qx, qy, qz)
        _set_vector(imu.angular_velocity, rate_x, rate_y, rate_z)
        _set_vector(imu.linear_acceleration, specific_force * up_x, specific_force * up_y,
                    specific_force * up_z)
        pose, twist = self.odometry.pose.pose, self.odometry.twist.twist
        pose.position.z = heave
        _set_quaternion(pose.orientation, qw, qx, qy, qz)
        _set_vector(twist.linear, heave_rate * up_x, heave_rate * up_y, heave_rate * up_z)
        _set_vector(twist.angular, rate_x, rate_y, rate_z)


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


def _set_vector(vector, x, y, z):
    vector.x, vector.y, vector.z = x, y, z


def _set_quaternion(quaternion, w, x, y, z):
    quaternion.w, quaternion.x, quaternion.y, quaternion.z = w, x, y, z
