"""Swapping from outside: ``sus switch`` against a running plant, the ``hold`` handover, and
the lifecycle services driven by a plain rclpy client, as ``ros2 lifecycle`` drives them.
"""

import os
import re
import signal
import subprocess
import sys
import time

import pytest
from diagnostic_msgs.msg import DiagnosticArray
from lifecycle_msgs.msg import Transition
from lifecycle_msgs.srv import ChangeState, GetAvailableTransitions, GetState
from node_processes import plant_statuses, ros_environment, swap_gap_problem
from sensor_msgs.msg import JointState

from sus.cli.switch import PLANT_COMMAND_TOPIC, Switcher
from sus.topics import (
    APPLIED_TOPIC,
    COMMAND_TOPIC,
    DIAGNOSTICS_TOPIC,
    FAIL_SAFE_FRAME,
    SUSPENSION_TOPIC,
    ControllerStatus,
)

SWITCH_DOMAIN_ID = 185
HOLD_DOMAIN_ID = 186
LIFECYCLE_DOMAIN_ID = 187
HUNG_DOMAIN_ID = 176
# Not the states: a recorder of fewer 1 kHz topics keeps up better.
TOPICS = {
    COMMAND_TOPIC: JointState,
    APPLIED_TOPIC: JointState,
    DIAGNOSTICS_TOPIC: DiagnosticArray,
}
SWAP_REPORT = re.compile(r'plant: swap /passive -> /continuous_skyhook at step (\d+), '
                         r'gap (\d+) steps')
SWAP = r'(\S+) -> (\S+) at step (\d+), gap (\d+) steps'
# The plant's log line as its run starts, with the log's wall-clock stamp [s].
PLANT_STARTED = re.compile(r'\[(\d+\.\d+)\] \[plant\]: running in realtime mode')


def start_controllers(start_node, domain_id, active, inactive, *ros_args):
    """Controller ``active`` active and ``inactive`` inactive, each under its law's name."""
    for law, state in ((active, 'active'), (inactive, 'inactive')):
        start_node('controller', domain_id, '-r', f'__node:={law}', '-p', f'law:={law}',
                   '-p', f'initial_state:={state}', *ros_args)


def stamp_step(message):
    return (message.header.stamp.sec * 10**9 + message.header.stamp.nanosec) // 1_000_000


def applied_segments(record):
    """[(source, first step, last step)] of damper/applied, in step order."""
    applied = record.by_step(APPLIED_TOPIC)
    segments = []
    for k in sorted(applied):
        source = applied[k].header.frame_id
        if segments and segments[-1][0] == source:
            segments[-1][2] = k
        else:
            segments.append([source, k, k])
    return [tuple(segment) for segment in segments]


@pytest.mark.timed
def test_sus_switch_swaps_a_running_plant(start_node, recorder):
    record = recorder(SWITCH_DOMAIN_ID, TOPICS)
    start_controllers(start_node, SWITCH_DOMAIN_ID, 'passive', 'continuous_skyhook')
    plant = start_node('plant', SWITCH_DOMAIN_ID)   # until stopped: sus switch may start slowly
    record.wait_for_publishers([SUSPENSION_TOPIC, COMMAND_TOPIC])
    start_node('road', SWITCH_DOMAIN_ID)
    assert record.spin_until(lambda: record.raw[APPLIED_TOPIC], 30.0), plant.output()
    record.spin_until(lambda: False, 1.0)

    switch = subprocess.run([sys.executable, '-m', 'sus.cli.main', 'switch',
                             '--to', 'continuous_skyhook'],
                            env=ros_environment(SWITCH_DOMAIN_ID), capture_output=True,
                            text=True, timeout=120.0)
    switched_s = time.time()
    assert switch.returncode == 0, switch.stdout + switch.stderr
    lines = switch.stdout.splitlines()
    assert lines[0] == 'sus switch: /continuous_skyhook active, /passive inactive', lines
    report = SWAP_REPORT.fullmatch(lines[1])
    assert report, lines
    record.spin_until(lambda: False, 1.0)
    assert plant.stop() == 0, plant.log.read_text()
    # This recorder, at ordinary priority beside three real-time nodes, may not have every
    # applied command: it was seen to get none after about the time sus switch started.
    record.wait_for_all_published('plant', [APPLIED_TOPIC])

    # The plant's account matches what the command printed.
    swap_step, gap = (int(group) for group in report.groups())
    swaps = {(status.last_swap, status.last_swap_gap_before_first_command_steps)
             for status in plant_statuses(record, ControllerStatus) if status.last_swap}
    assert len(swaps) == 1, swaps
    swap, before = swaps.pop()
    assert swap == f'/passive -> /continuous_skyhook at step {swap_step}, gap {gap} steps'
    # What it applied: passive, then continuous skyhook from the step of the swap on, as far
    # as this recorder has it (see above), and by the plant's own account to the end.
    sources = {k: message.header.frame_id
               for k, message in record.by_step(APPLIED_TOPIC).items()
               if message.header.frame_id != FAIL_SAFE_FRAME}
    assert sources, 'no applied command recorded'
    assert all(source == ('/passive' if k < swap_step else '/continuous_skyhook')
               for k, source in sources.items()), applied_segments(record)
    assert plant_statuses(record, ControllerStatus)[-1].controller == '/continuous_skyhook'
    # Once passive is inactive, it commands no more: it answered no state published after
    # sus switch returned. State k goes out at the earliest k steps after the plant logged
    # its start (a late plant publishes it later, never earlier).
    passive_steps = [stamp_step(command) for command in record.messages(COMMAND_TOPIC)
                     if command.header.frame_id == '/passive']
    started_s = float(PLANT_STARTED.search(plant.log.read_text()).group(1))
    assert max(passive_steps) < (switched_s - started_s) * 1000, \
        f'{switch.stdout}\n{plant.log.read_text()}'
    # Within the margin, where the machine kept the run in real time.
    problem = swap_gap_problem(gap, before, plant_statuses(record, ControllerStatus)[-1])
    assert not problem, f'{problem}\n{plant.log.read_text()}'


@pytest.mark.timed
def test_sus_switch_away_from_a_hung_owner_hands_over_at_once_and_names_it(start_node,
                                                                           recorder):
    """The owner stopped (SIGSTOP): sus switch, a participant it never discovers, hands the
    dampers over first and waits for it half a second, not --timeout (it took 11-15 s, the
    plant in fail-safe throughout, saying nothing of the hung node)."""
    record = recorder(HUNG_DOMAIN_ID, {DIAGNOSTICS_TOPIC: DiagnosticArray})
    hung = start_node('controller', HUNG_DOMAIN_ID, '-r', '__node:=passive',
                      '-p', 'law:=passive').process
    start_node('controller', HUNG_DOMAIN_ID, '-r', '__node:=continuous_skyhook',
               '-p', 'law:=continuous_skyhook', '-p', 'initial_state:=inactive')
    plant = start_node('plant', HUNG_DOMAIN_ID)
    start_node('road', HUNG_DOMAIN_ID)

    def owner():
        statuses = plant_statuses(record, ControllerStatus)
        return statuses[-1].owner if statuses else None

    assert record.spin_until(lambda: owner() == '/passive', 30.0), plant.output()
    os.kill(hung.pid, signal.SIGSTOP)
    try:
        record.spin_until(lambda: False, 0.2)
        started = time.monotonic()
        switch = subprocess.run([sys.executable, '-m', 'sus.cli.main', 'switch',
                                 '--to', 'continuous_skyhook', '--timeout', '30'],
                                env=ros_environment(HUNG_DOMAIN_ID), capture_output=True,
                                text=True, timeout=120.0)
        took_s = time.monotonic() - started
    finally:
        os.kill(hung.pid, signal.SIGCONT)
    assert switch.returncode == 0, switch.stdout + switch.stderr
    lines = switch.stdout.splitlines()
    assert lines[:2] == ['sus switch: /continuous_skyhook active',
                         '/passive: no answer to get_state, left as it was'], lines
    assert re.fullmatch(r'plant: swap /passive -> /continuous_skyhook at step \d+, '
                        r'gap \d+ steps', lines[2]), lines
    # Starting Python and joining the domain take most of it; the switch, half a second.
    assert took_s < 8.0, (took_s, switch.stdout)
    assert record.spin_until(lambda: owner() == '/continuous_skyhook', 5.0)
    assert "control resumed by '/continuous_skyhook'" in plant.output()


@pytest.mark.timed
def test_hold_handover_holds_the_last_command(start_node, recorder):
    """Break before make, with a watchdog long enough not to trip: from the outgoing
    controller's last command until the incoming one's first is applied, the plant applies
    that last command unchanged, and reports every such step as the swap's gap.
    """
    record = recorder(HOLD_DOMAIN_ID, TOPICS)
    start_controllers(start_node, HOLD_DOMAIN_ID, 'continuous_skyhook', 'passive',
                      '-p', 'handover:=hold')
    plant = start_node('plant', HOLD_DOMAIN_ID, '-p', 'duration_s:=4.0',
                       '-p', 'watchdog_timeout_steps:=2000')
    switching = recorder(HOLD_DOMAIN_ID, {}, name='switcher')
    switcher = Switcher(switching.node, switching.executor, timeout_s=30.0)
    assert switcher.state('/passive') == 'inactive'
    record.wait_for_publishers([SUSPENSION_TOPIC, COMMAND_TOPIC])
    start_node('road', HOLD_DOMAIN_ID)
    assert record.spin_until(lambda: record.raw[APPLIED_TOPIC], 30.0), plant.output()
    record.spin_until(lambda: False, 1.0)

    switcher.transition('/continuous_skyhook', Transition.TRANSITION_DEACTIVATE, 'inactive')
    record.spin_until(lambda: False, 0.1)
    switcher.hand_over('/passive', PLANT_COMMAND_TOPIC)
    switcher.transition('/passive', Transition.TRANSITION_ACTIVATE, 'active')
    assert record.spin_while(plant, timeout=60.0) == 0, plant.output()
    record.spin_until(lambda: False, 0.2)

    commands = record.messages(COMMAND_TOPIC)
    outgoing = [c for c in commands if c.header.frame_id == '/continuous_skyhook']
    incoming = [c for c in commands if c.header.frame_id == '/passive']
    last_out, first_in = stamp_step(outgoing[-1]), stamp_step(incoming[0])
    assert first_in > last_out + 50   # the 100 ms break

    segments = applied_segments(record)
    assert [source for source, *_ in segments] == ['/continuous_skyhook', '/passive'], segments
    # The first step applying a command of passive: after its first, later where that one
    # came too late (the time it takes is the swap test's, not this one's).
    switched = segments[1][1]
    assert first_in < switched
    applied = record.by_step(APPLIED_TOPIC)
    held = [applied[k] for k in range(last_out + 1, switched) if k in applied]
    assert len(held) > 0.8 * (switched - last_out - 1)
    # Held unchanged: the outgoing controller's last command, from the step it reached the
    # plant on (it may come a step or two late; till then, the one before it).
    last_commands = [tuple(c.position) for c in outgoing[-4:]]
    values = [tuple(message.position) for message in held]
    first_held = values.index(values[-1])
    assert values[-1] in last_commands and first_held <= 3, (first_held, values[-1])
    assert set(values[first_held:]) == {values[-1]}
    assert all(last_commands.index(before) < last_commands.index(values[-1])
               for before in values[:first_held])
    assert {tuple(applied[k].position) for k in applied if k >= switched} \
        <= {tuple(c.position) for c in incoming}
    swaps = {(status.last_swap, status.last_swap_gap_before_first_command_steps)
             for status in plant_statuses(record, ControllerStatus) if status.last_swap}
    assert len(swaps) == 1, swaps
    swap, before = swaps.pop()
    old, new, step, gap = re.fullmatch(SWAP, swap).groups()
    # Done once passive answers in time: at its first applied step, or later where the
    # machine kept it late.
    assert (old, new) == ('/continuous_skyhook', '/passive') and int(step) >= switched
    assert int(gap) >= switched - last_out - 2
    # Nearly all of it before passive's first command: the break, not the swap.
    assert before >= first_in - last_out - 2


@pytest.mark.parametrize('handover, answered', [('state', [5, 6]), ('hold', [6])])
def test_handover_policy(handover, answered):
    """On activation, ``state`` answers at once the newest state received while inactive;
    ``hold`` answers from the next state on. Inactive, neither answers.
    """
    import rclpy
    from rclpy.serialization import serialize_message
    from sensor_msgs.msg import JointState

    from sus.cdr import header_stamp_ns
    from sus.nodes.controller import ControllerNode
    from sus.topics import CORNER_NAMES, set_stamp

    argv = ['controller', '--ros-args', '-p', 'law:=passive', '-p', 'initial_state:=inactive',
            '-p', f'handover:={handover}', '-p', 'realtime_priority:=0']
    rclpy.init(args=argv, domain_id=LIFECYCLE_DOMAIN_ID)
    try:
        node = ControllerNode(argv)
        node.start()
        commands = []
        publisher = node.publisher.publisher   # the rclpy publisher the node's counts wrap
        publish = publisher.publish
        publisher.publish = lambda data: (   # the command's CDR bytes
            commands.append(header_stamp_ns(data) // 1_000_000), publish(data))

        def state(step):
            message = JointState(name=CORNER_NAMES, velocity=[0.1 * step] * len(CORNER_NAMES))
            set_stamp(message.header.stamp, step * 1_000_000)
            node.on_state(serialize_message(message))   # passive reads one topic

        for step in range(6):
            state(step)
        assert commands == []
        node.trigger_activate()
        state(6)
        assert commands == answered
        node.destroy_node()
    finally:
        rclpy.shutdown()


def test_lifecycle_services_as_ros2_lifecycle_uses_them(start_node, recorder):
    """``ros2 lifecycle get`` calls get_state; ``ros2 lifecycle set NODE LABEL`` looks the
    label up with get_available_transitions and sends that transition to change_state.
    """
    start_node('controller', LIFECYCLE_DOMAIN_ID, '-r', '__node:=shadow',
               '-p', 'initial_state:=unconfigured')
    client = recorder(LIFECYCLE_DOMAIN_ID, {}, name='lifecycle_client')
    node = client.node
    services = {name: node.create_client(kind, f'/shadow/{name}') for name, kind in (
        ('get_state', GetState), ('change_state', ChangeState),
        ('get_available_transitions', GetAvailableTransitions))}
    assert client.spin_until(lambda: all(s.service_is_ready() for s in services.values()),
                             30.0)

    def call(name, request):
        answer = client.call(services[name], request)
        assert answer is not None, name
        return answer

    # Until each service has matched this client's reply reader it drops its answers: ask
    # the idempotent ones until they answer, as a user retries `ros2 lifecycle get`.
    for name, kind in (('get_state', GetState), ('get_available_transitions',
                                                 GetAvailableTransitions)):
        answer = client.call(services[name], kind.Request(), timeout=1.0, attempts=30)
        assert answer is not None, name

    def get():
        return call('get_state', GetState.Request()).current_state.label

    def set_(label):
        available = call('get_available_transitions',
                         GetAvailableTransitions.Request()).available_transitions
        transitions = {t.transition.label: t.transition for t in available}
        if label not in transitions:
            return None
        return call('change_state', ChangeState.Request(transition=transitions[label])).success

    assert get() == 'unconfigured'
    assert set_('activate') is None   # not offered from unconfigured
    assert set_('configure') is True and get() == 'inactive'
    assert set_('activate') is True and get() == 'active'
    assert set_('deactivate') is True and get() == 'inactive'
    assert set_('cleanup') is True and get() == 'unconfigured'
    assert set_('configure') is True and get() == 'inactive'
    # By label alone, as a client that skips the lookup may send it.
    request = ChangeState.Request(transition=Transition(label='activate'))
    assert call('change_state', request).success and get() == 'active'
    request = ChangeState.Request(transition=Transition(label='no_such_transition'))
    assert not call('change_state', request).success and get() == 'active'
    # One the state has not, by id, as `ros2 lifecycle set` sends it: rclpy raised it out of
    # the service, and the node died.
    request = ChangeState.Request(transition=Transition(id=Transition.TRANSITION_CONFIGURE))
    assert not call('change_state', request).success and get() == 'active'
    assert set_('shutdown') is True and get() == 'finalized'


def test_a_state_that_is_not_a_joint_state_is_ignored():
    """Bytes a stray publisher sends on a state topic (not a JointState's CDR), or a state
    without the corners, are ignored with a warning; the next good state is answered."""
    import rclpy
    from rclpy.serialization import serialize_message
    from sensor_msgs.msg import JointState

    from sus.cdr import header_stamp_ns
    from sus.nodes.controller import ControllerNode
    from sus.topics import CORNER_NAMES, set_stamp

    argv = ['controller', '--ros-args', '-p', 'law:=passive', '-p', 'realtime_priority:=0']
    rclpy.init(args=argv, domain_id=LIFECYCLE_DOMAIN_ID)
    try:
        node = ControllerNode(argv)
        node.start()
        commands = []
        publisher = node.publisher.publisher
        publish = publisher.publish
        publisher.publish = lambda data: (
            commands.append(header_stamp_ns(data) // 1_000_000), publish(data))
        good = JointState(name=CORNER_NAMES, velocity=[0.1] * len(CORNER_NAMES))
        set_stamp(good.header.stamp, 2_000_000)
        short = JointState(name=CORNER_NAMES[:4], velocity=[0.1] * 4)
        set_stamp(short.header.stamp, 1_000_000)
        for data in (b'not a state', b'\x00\x01\x00\x00' + bytes(3), serialize_message(short)):
            node.on_state(data)   # passive reads one topic
        assert commands == []
        node.on_state(serialize_message(good))
        assert commands == [2]
        node.destroy_node()
    finally:
        rclpy.shutdown()
