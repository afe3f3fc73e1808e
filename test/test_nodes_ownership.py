"""No one but the owner drives the dampers: a stray publisher's commands are ignored and
counted, a second writer under the owner's name is reported at ERROR; an owner named that
never commands is warned of (docs/topics.md, "Controllers")."""

import pytest
from diagnostic_msgs.msg import DiagnosticArray
from node_processes import plant_statuses
from sensor_msgs.msg import JointState

from sus.cdr import header_stamp_ns
from sus.topics import (
    APPLIED_TOPIC,
    COMMAND_TOPIC,
    DIAGNOSTICS_TOPIC,
    ERROR,
    FAIL_SAFE_FRAME,
    SUSPENSION_TOPIC,
    ControllerStatus,
    set_stamp,
)
from sus_plant import CORNERS

DOMAIN_ID = 171
SILENT_OWNER_DOMAIN_ID = 215
OWNER, STRAY = '/controller', '/stray'


def command(frame_id, stamp_ns, current_A):
    message = JointState(name=list(CORNERS), position=[current_A] * 8)
    message.header.frame_id = frame_id
    set_stamp(message.header.stamp, stamp_ns)
    return message


@pytest.mark.timed
def test_a_stray_publisher_cannot_take_the_dampers_and_a_spoofer_is_reported(start_node,
                                                                               recorder):
    """Lockstep, the owner's part played here: each state is answered by the owner (0.5 A),
    then by a second writer under its name (1.5 A), then by a stray publisher under its own
    (1.2 A)."""
    # A node of the owner's name: the plant applies the owner's commands from its writers
    # only (test_nodes_impersonation.py has a writer of another node under that name).
    record = recorder(DOMAIN_ID, {DIAGNOSTICS_TOPIC: DiagnosticArray,
                                  SUSPENSION_TOPIC: JointState, APPLIED_TOPIC: JointState},
                      name='controller')
    owner, spoofer, stray = (record.node.create_publisher(JointState, COMMAND_TOPIC, 10)
                             for _ in range(3))
    plant = start_node('plant', DOMAIN_ID, '-p', 'mode:=lockstep', '-p', 'duration_s:=0.3',
                       '-p', f'owner:={OWNER}')
    start_node('road', DOMAIN_ID)
    record.wait_for_publishers([SUSPENSION_TOPIC, APPLIED_TOPIC])
    assert record.spin_until(lambda: all(p.get_subscription_count() > 0
                                         for p in (owner, spoofer, stray)), 30.0)
    answered = set()

    def answer_newest():
        if record.raw[SUSPENSION_TOPIC]:
            stamp_ns = header_stamp_ns(record.raw[SUSPENSION_TOPIC][-1])
            if stamp_ns not in answered:
                answered.add(stamp_ns)
                owner.publish(command(OWNER, stamp_ns, 0.5))
                spoofer.publish(command(OWNER, stamp_ns, 1.5))
                stray.publish(command(STRAY, stamp_ns, 1.2))
        return plant.process.poll() is not None

    assert record.spin_until(answer_newest, 60.0), plant.output()
    assert plant.wait(10.0) == 0, plant.output()
    record.spin_until(lambda: False, 0.5)

    applied = record.messages(APPLIED_TOPIC)
    assert {m.header.frame_id for m in applied} <= {OWNER, FAIL_SAFE_FRAME}
    # Whichever of the two under the owner's name came first (DDS does not order writers):
    # never the stray's.
    assert {m.position[0] for m in applied if m.header.frame_id == OWNER} <= {0.5, 1.5}
    status = plant_statuses(record, ControllerStatus)[-1]
    assert (status.controller, status.owner) == (OWNER, OWNER)
    assert status.commands_ignored > 0 and status.commands_duplicated > 0, status
    assert status.level == ERROR
    assert f"two commands from '{OWNER}' answer step" in status.message
    output = plant.output()
    assert f"two commands from '{OWNER}' answer step" in output   # logged at ERROR
    assert f"ignoring commands from '{STRAY}': the dampers are owned by '{OWNER}'" in output


def set_owner(record, client, owner):
    from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
    from rcl_interfaces.srv import SetParameters

    request = SetParameters.Request(parameters=[Parameter(name='owner', value=ParameterValue(
        type=ParameterType.PARAMETER_STRING, string_value=owner))])
    answer = record.call(client, request, timeout=1.0, attempts=10)
    assert answer is not None and answer.results[0].successful, answer


@pytest.mark.timed
def test_an_owner_that_never_commands_is_warned_of_once_and_a_relative_one_qualified(
        start_node, recorder):
    """``/ghost``, no node, is taken (a controller may start after) and warned of once,
    a second later, off the loop; ``controller`` is /controller, as ROS resolves it."""
    from rcl_interfaces.srv import SetParameters

    record = recorder(SILENT_OWNER_DOMAIN_ID, {DIAGNOSTICS_TOPIC: DiagnosticArray})
    start_node('controller', SILENT_OWNER_DOMAIN_ID)
    plant = start_node('plant', SILENT_OWNER_DOMAIN_ID)
    start_node('road', SILENT_OWNER_DOMAIN_ID)
    client = record.node.create_client(SetParameters, '/plant/set_parameters')

    def owner():
        statuses = plant_statuses(record, ControllerStatus)
        return statuses[-1].owner if statuses else None

    assert record.spin_until(lambda: owner() == OWNER, 30.0), plant.output()
    set_owner(record, client, '/ghost')
    assert record.spin_until(lambda: owner() == '/ghost', 5.0)
    warning = ("owner '/ghost' is no node on the graph and has sent no command in 1 s: "
               f"'{OWNER}' keeps the dampers until it does")
    assert record.spin_until(lambda: warning in plant.output(), 5.0), plant.output()
    set_owner(record, client, 'controller')
    assert record.spin_until(lambda: owner() == OWNER, 5.0)
    record.spin_until(lambda: False, 1.5)   # past a second warning's time
    output = plant.output()
    warned = [line for line in output.splitlines() if '[plant]: owner ' in line]
    assert len(warned) == 1 and warned[0].startswith('[WARN] '), warned
    assert f"'{OWNER}' owns the dampers from now on (was '/ghost')" in output
    assert plant_statuses(record, ControllerStatus)[-1].controller == OWNER
