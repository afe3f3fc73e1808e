"""Bad damper commands are rejected, counted on /diagnostics, and never integrated."""

import math

import pytest
from diagnostic_msgs.msg import DiagnosticArray
from node_processes import next_plant_status
from sensor_msgs.msg import JointState

from sus.topics import (
    COMMAND_TOPIC,
    DIAGNOSTICS_TOPIC,
    SUSPENSION_TOPIC,
    WARN,
    LoopStatus,
)
from sus_plant import CORNERS

DOMAIN_ID = 137
BEST_EFFORT_DOMAIN_ID = 177
BAD_COMMANDS = {
    'nan': dict(name=list(CORNERS), position=[math.nan] + [0.5] * 7),
    'inf': dict(name=list(CORNERS), position=[math.inf] * 8),
    'out of range': dict(name=list(CORNERS), position=[3.0] * 8),
    'negative': dict(name=list(CORNERS), position=[-0.1] * 8),
    'wrong length': dict(name=list(CORNERS), position=[0.5] * 7),
    'unknown name': dict(name=list(CORNERS[:7]) + ['axle5_left'], position=[0.5] * 8),
    'nan force': dict(name=list(CORNERS), position=[0.5] * 8, effort=[math.nan] * 8),
}
GOOD_COMMAND = dict(name=list(reversed(CORNERS)), position=[1.0] * 8, effort=[0.0] * 8)


@pytest.mark.timed
def test_bad_commands_are_rejected_and_counted(start_node, recorder):
    record = recorder(DOMAIN_ID, {DIAGNOSTICS_TOPIC: DiagnosticArray,
                                  SUSPENSION_TOPIC: JointState})
    publisher = record.node.create_publisher(JointState, COMMAND_TOPIC, 10)
    start_node('road', DOMAIN_ID)
    plant = start_node('plant', DOMAIN_ID, '-p', 'wait_for_controller:=false')
    record.wait_for_publishers([SUSPENSION_TOPIC, DIAGNOSTICS_TOPIC])
    assert record.spin_until(lambda: publisher.get_subscription_count() > 0, 30.0)
    record.spin_until(lambda: False, 0.5)
    publisher.publish(b'\x00\x01\x00\x00 not a JointState')   # a stray publisher of bytes
    record.spin_until(lambda: False, 0.05)
    for fields in [*BAD_COMMANDS.values(), GOOD_COMMAND]:
        publisher.publish(JointState(**fields))   # stamp 0: always a valid plant step
        record.spin_until(lambda: False, 0.05)
    status = next_plant_status(record, LoopStatus)
    assert status is not None and plant.process.poll() is None, plant.output()
    assert status.commands_received == len(BAD_COMMANDS) + 2
    assert status.commands_rejected == len(BAD_COMMANDS) + 1
    assert status.level == WARN and 'rejected' in status.message
    assert 'effort' in status.last_rejection
    states = record.messages(SUSPENSION_TOPIC)
    assert all(math.isfinite(x) for m in states for x in (*m.position, *m.velocity, *m.effort))
    assert 'command rejected' in plant.output()


def test_a_controller_publishing_best_effort_is_heard(start_node, recorder):
    # The loops read best effort (sus.topics.LOOP_RELIABILITY): a controller of the user's
    # own with rclpy's sensor-data QoS matches the plant; a reliable reader would not.
    from rclpy.qos import qos_profile_sensor_data

    record = recorder(BEST_EFFORT_DOMAIN_ID, {DIAGNOSTICS_TOPIC: DiagnosticArray})
    publisher = record.node.create_publisher(JointState, COMMAND_TOPIC,
                                             qos_profile_sensor_data)
    start_node('road', BEST_EFFORT_DOMAIN_ID)
    plant = start_node('plant', BEST_EFFORT_DOMAIN_ID, '-p', 'wait_for_controller:=false')
    record.wait_for_publishers([DIAGNOSTICS_TOPIC])
    assert record.spin_until(lambda: publisher.get_subscription_count() > 0, 30.0)
    # Matched on this side; best effort drops what comes before the plant's side matches.
    record.spin_until(lambda: False, 0.5)
    for _ in range(3):
        publisher.publish(JointState(**GOOD_COMMAND))
        record.spin_until(lambda: False, 0.05)
    status = next_plant_status(record, LoopStatus)
    assert status is not None, plant.output()
    assert status.commands_received == 3 and status.commands_rejected == 0, plant.output()
