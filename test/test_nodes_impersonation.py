"""A command under the owner's name is the owner's only if its writer is the owner node's:
a stray node that writes frame_id = the owner's name, answering each state, never drives the
dampers, in lockstep or in real time; the plant says so at ERROR, naming the stray node and
the name it claimed; the owner keeps driving them (docs/topics.md, "Controllers")."""

import signal

import pytest
from diagnostic_msgs.msg import DiagnosticArray
from node_processes import plant_statuses
from sensor_msgs.msg import JointState
from test_nodes_ownership import command

from sus.cdr import header_stamp_ns
from sus.topics import (
    APPLIED_TOPIC,
    COMMAND_TOPIC,
    DIAGNOSTICS_TOPIC,
    ERROR,
    FAIL_SAFE_FRAME,
    SUSPENSION_TOPIC,
    ControllerStatus,
)

LOCKSTEP_DOMAIN_ID = 180
REALTIME_DOMAIN_ID = 181
OWNER, STRAY = '/controller', '/stray1'
STRAY_A = 1.2345     # the stray's current: no law of ours commands it
OWNER_A = 0.5
# What the plant says of it (sus.nodes.arbiter, sus.nodes.plant_report).
IMPERSONATION = f"'{STRAY}' commands under the name '{OWNER}', not its own"


def assert_impersonation_reported(record, plant):
    statuses = plant_statuses(record, ControllerStatus)
    # At ERROR, saying it, unless a fail-safe (which a loaded machine can give) takes the
    # message meanwhile.
    assert any(s.level == ERROR and IMPERSONATION in s.message for s in statuses), statuses
    status = statuses[-1]
    assert status.commands_impersonated > 0, status
    assert status.owner == OWNER
    said = [line for line in plant.output().splitlines()
            if IMPERSONATION in line and ': controllers: ' not in line]   # the run's summary
    assert len(said) == 1 and said[0].startswith('[ERROR] '), plant.output()
    return status


@pytest.mark.timed
def test_a_stray_node_under_the_owners_name_is_never_applied_in_lockstep(start_node,
                                                                         recorder):
    """Lockstep, the owner and the stray played here by two nodes of their own: each state
    is answered by the stray first (STRAY_A, frame_id /controller), then by /controller."""
    record = recorder(LOCKSTEP_DOMAIN_ID, {DIAGNOSTICS_TOPIC: DiagnosticArray,
                                           SUSPENSION_TOPIC: JointState,
                                           APPLIED_TOPIC: JointState}, name='controller')
    stray_node = recorder(LOCKSTEP_DOMAIN_ID, {}, name=STRAY[1:])
    owner = record.node.create_publisher(JointState, COMMAND_TOPIC, 10)
    stray = stray_node.node.create_publisher(JointState, COMMAND_TOPIC, 10)
    plant = start_node('plant', LOCKSTEP_DOMAIN_ID, '-p', 'mode:=lockstep', '-p',
                       'duration_s:=0.5', '-p', f'owner:={OWNER}')
    start_node('road', LOCKSTEP_DOMAIN_ID)
    record.wait_for_publishers([SUSPENSION_TOPIC, APPLIED_TOPIC])
    assert record.spin_until(lambda: all(p.get_subscription_count() > 0
                                         for p in (owner, stray)), 30.0)
    record.spin_until(lambda: False, 1.0)   # the plant has the nodes' names by now
    answered = set()

    def answer_newest():
        if record.raw[SUSPENSION_TOPIC]:
            stamp_ns = header_stamp_ns(record.raw[SUSPENSION_TOPIC][-1])
            if stamp_ns not in answered:
                answered.add(stamp_ns)
                stray.publish(command(OWNER, stamp_ns, STRAY_A))
                owner.publish(command(OWNER, stamp_ns, OWNER_A))
        return plant.process.poll() is not None

    assert record.spin_until(answer_newest, 60.0), plant.output()
    assert plant.wait(10.0) == 0, plant.output()
    record.spin_until(lambda: False, 0.5)

    applied = record.messages(APPLIED_TOPIC)
    assert len(applied) >= 400, len(applied)
    assert {m.header.frame_id for m in applied} <= {OWNER, FAIL_SAFE_FRAME}
    assert {m.position[0] for m in applied if m.header.frame_id == OWNER} == {OWNER_A}
    status = assert_impersonation_reported(record, plant)
    assert status.controller == OWNER
    assert status.commands_duplicated == 0, status   # the stray's are not the owner's


@pytest.mark.timed
def test_a_stray_node_under_the_owners_name_is_never_applied_in_real_time(start_node,
                                                                          recorder):
    """Real time, our controller owning the dampers and a stray node answering each state
    as it comes with STRAY_A under /controller's name; the controller stopped (SIGSTOP) for
    half a second in the middle, when the stray's commands are the only ones."""
    stray_node = recorder(REALTIME_DOMAIN_ID, {DIAGNOSTICS_TOPIC: DiagnosticArray,
                                               APPLIED_TOPIC: JointState}, name=STRAY[1:])
    stray = stray_node.node.create_publisher(JointState, COMMAND_TOPIC, 10)
    answered = []

    def answer(data):
        stamp_ns = header_stamp_ns(data)
        if not answered or stamp_ns > answered[-1]:
            answered.append(stamp_ns)
            stray.publish(command(OWNER, stamp_ns, STRAY_A))

    from rclpy.qos import qos_profile_sensor_data
    stray_node.node.create_subscription(JointState, SUSPENSION_TOPIC, answer,
                                        qos_profile_sensor_data, raw=True)
    controller = start_node('controller', REALTIME_DOMAIN_ID, '-p', 'law:=passive')
    plant = start_node('plant', REALTIME_DOMAIN_ID, '-p', 'duration_s:=4.0', '-p',
                       f'owner:={OWNER}')
    start_node('road', REALTIME_DOMAIN_ID)
    stray_node.wait_for_publishers([SUSPENSION_TOPIC, APPLIED_TOPIC])
    assert stray_node.spin_until(lambda: len(stray_node.raw[APPLIED_TOPIC]) >= 1000, 30.0), \
        plant.output()
    controller.process.send_signal(signal.SIGSTOP)
    try:
        stray_node.spin_until(lambda: False, 0.5)
    finally:
        controller.process.send_signal(signal.SIGCONT)
    assert stray_node.spin_until(lambda: plant.process.poll() is not None, 30.0), \
        plant.output()
    assert plant.wait(10.0) == 0, plant.output()
    assert stray_node.wait_for_all_published('plant', [APPLIED_TOPIC]), plant.output()
    assert len(answered) > 1000   # the stray kept answering

    applied = stray_node.messages(APPLIED_TOPIC)
    assert STRAY_A not in {m.position[0] for m in applied}
    assert {m.header.frame_id for m in applied} <= {OWNER, FAIL_SAFE_FRAME}
    driven = sum(m.header.frame_id == OWNER for m in applied)
    assert driven > len(applied) // 2, (driven, len(applied))   # the controller drove it
    status = assert_impersonation_reported(stray_node, plant)
    assert status.controller == OWNER
