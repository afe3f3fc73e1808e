"""The nodes' topics (docs/topics.md) as the bag tools read and write them.

Every topic used here is a sensor_msgs/msg/JointState with the 8 corners as ``name``,
stamped with the plant time the values apply to; position / velocity / effort carry one
Outputs field each (sus_plant.model.Outputs, SI units)::

    /suspension/state   deflection, deflection_rate, damper_force
    /body/corner_state  corner_position, corner_velocity, (empty)
    /wheel/state        wheel_position, wheel_velocity, tyre_force
    /damper/applied     current_A, (empty), (empty)      frame_id: the controller, or fail_safe
    /damper/command     current_A, (empty), force_N      frame_id: the controller

All but the command come from the plant, which in lockstep loses nothing to a slow reader.
The three state topics hold the plant's whole state and, with the tyre force, the road
under it (sus_plant.model.VehicleModel.states_from_corners), so the analysis recomputes
every other output with the model. The command gives the force demand. Names are those of
a set run in the root namespace (sus.topics.resolved).
"""

import numpy as np

from sus.topics import (
    APPLIED_TOPIC,
    BODY_TOPIC,
    COMMAND_TOPIC,
    SUSPENSION_TOPIC,
    WHEEL_TOPIC,
    resolved,
)

#: recorded topic -> (position, velocity, effort) field names
PLANT_TOPICS = {
    resolved(SUSPENSION_TOPIC): ('deflection', 'deflection_rate', 'damper_force'),
    resolved(BODY_TOPIC): ('corner_position', 'corner_velocity', None),
    resolved(WHEEL_TOPIC): ('wheel_position', 'wheel_velocity', 'tyre_force'),
}
APPLIED = resolved(APPLIED_TOPIC)
COMMAND = resolved(COMMAND_TOPIC)
APPLIED_FIELDS = ('current_A', None, None)
COMMAND_FIELDS = ('current_A', None, 'force_N')
ALL_TOPICS = (*PLANT_TOPICS, APPLIED, COMMAND)


def stamp_ns(message):
    """Header stamp of a deserialised message [ns]."""
    return message.header.stamp.sec * 1_000_000_000 + message.header.stamp.nanosec


def arrays(message, fields):
    """{field: (n,) array} of a JointState's position / velocity / effort per ``fields``."""
    values = (message.position, message.velocity, message.effort)
    return {field: np.asarray(value, dtype=float)
            for field, value in zip(fields, values, strict=True) if field is not None}
