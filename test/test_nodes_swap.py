"""Live swaps: passive -> onoff_skyhook -> continuous_skyhook -> passive in one real-time run.

Each swap goes through the standard lifecycle services (sus.cli.switch.Switcher, as
``sus switch`` and ``ros2 lifecycle set`` do). The plant reports each swap with its gap; the
currents it applied (damper/applied) come, step by step, from one controller at a time, and
each controller's currents are what its law computes offline from the recorded states.
"""

import re
from collections import Counter

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticArray
from node_processes import plant_statuses, swap_gap_problem
from sensor_msgs.msg import JointState

from sus.cli.switch import Switcher
from sus.config import load_law, load_model
from sus.topics import (
    APPLIED_TOPIC,
    BODY_TOPIC,
    COMMAND_TOPIC,
    DIAGNOSTICS_TOPIC,
    FAIL_SAFE_FRAME,
    SUSPENSION_TOPIC,
    ControllerStatus,
)
from sus_controller import Measurement

DOMAIN_ID = 110
LAWS = ('passive', 'onoff_skyhook', 'continuous_skyhook')
SEGMENT_S = 1.5
# Room for the three swaps, each a few service calls, on a loaded machine.
DURATION_S = 4 * SEGMENT_S + 8.0
TOPICS = {
    SUSPENSION_TOPIC: JointState,
    BODY_TOPIC: JointState,
    COMMAND_TOPIC: JointState,
    APPLIED_TOPIC: JointState,
    DIAGNOSTICS_TOPIC: DiagnosticArray,
}
SWAP = re.compile(r'(\S+) -> (\S+) at step (\d+), gap (\d+) steps')


def stamp_step(message):
    return (message.header.stamp.sec * 10**9 + message.header.stamp.nanosec) // 1_000_000


@pytest.mark.timed
def test_swaps_during_a_realtime_run(start_node, recorder):
    record = recorder(DOMAIN_ID, TOPICS)
    for law in LAWS:
        start_node('controller', DOMAIN_ID, '-r', f'__node:={law}', '-p', f'law:={law}',
                   '-p', f'initial_state:={"active" if law == "passive" else "inactive"}')
    plant = start_node('plant', DOMAIN_ID, '-p', f'duration_s:={DURATION_S}')
    # Its own node: service answers must not queue behind the recorder's messages.
    switching = recorder(DOMAIN_ID, {}, name='switcher')
    switcher = Switcher(switching.node, switching.executor, timeout_s=30.0)
    for law in LAWS:   # discovered before the run, so that a swap waits for nothing
        assert switcher.state(f'/{law}') == ('active' if law == 'passive' else 'inactive')
    record.wait_for_publishers([SUSPENSION_TOPIC, COMMAND_TOPIC])
    start_node('road', DOMAIN_ID)
    assert record.spin_until(lambda: record.raw[APPLIED_TOPIC], 30.0), plant.output()

    for target, outgoing in (('onoff_skyhook', 'passive'),
                             ('continuous_skyhook', 'onoff_skyhook'),
                             ('passive', 'continuous_skyhook')):
        record.spin_until(lambda: False, SEGMENT_S)
        assert switcher.switch(target, [outgoing]) == [f'/{outgoing}']
        assert switcher.state(f'/{outgoing}') == 'inactive'
    assert record.spin_while(plant, timeout=60.0) == 0, plant.output()
    record.wait_for_all_published('plant', [APPLIED_TOPIC])

    # The plant's account: three swaps, in order, none leaving a step without a command.
    swaps = sorted({(*SWAP.match(status.last_swap).groups(),
                     status.last_swap_gap_before_first_command_steps)
                    for status in plant_statuses(record, ControllerStatus) if status.last_swap},
                   key=lambda swap: int(swap[2]))
    assert [(old, new) for old, new, *_ in swaps] == [
        ('/passive', '/onoff_skyhook'), ('/onoff_skyhook', '/continuous_skyhook'),
        ('/continuous_skyhook', '/passive')], swaps
    gaps = [int(gap) for *_, gap, _ in swaps]
    gaps_before = [int(before) for *_, before in swaps]

    # What it applied: one controller at a time, in the order of the swaps, never mixed.
    applied = record.by_step(APPLIED_TOPIC)
    sources = [applied[k].header.frame_id for k in sorted(applied)]
    sources = [source for source in sources if source != FAIL_SAFE_FRAME]
    segments = [source for i, source in enumerate(sources)
                if i == 0 or source != sources[i - 1]]
    assert segments == ['/passive', '/onoff_skyhook', '/continuous_skyhook', '/passive'], \
        segments

    # Each controller's currents are its law's, computed offline from the recorded states.
    model, _ = load_model()
    laws = {f'/{law}': load_law(law, model.damper) for law in LAWS}
    suspension = record.by_step(SUSPENSION_TOPIC)
    body = record.by_step(BODY_TOPIC)
    commanded = {}   # {(source, step answered): currents}
    for command in record.messages(COMMAND_TOPIC):
        k = stamp_step(command)
        if k not in suspension or k not in body:
            continue
        rate = np.array(suspension[k].velocity)
        measurement = Measurement(corner_velocity=np.array(body[k].velocity),
                                  deflection_rate=rate)
        expected = laws[command.header.frame_id].update(measurement).current_A
        np.testing.assert_allclose(command.position, expected, rtol=0, atol=1e-12)
        commanded[command.header.frame_id, k] = tuple(command.position)
    assert {source for source, _ in commanded} == set(laws)
    # Every step applied the currents of a command its controller sent for one of the states
    # the watchdog allows (step k is taken before any answer to state k is served), judged
    # where the recorder holds all of them: it can miss commands, the plant cannot.
    checked = Counter()
    for k, message in applied.items():
        source = message.header.frame_id
        if source == FAIL_SAFE_FRAME:
            continue
        answers = [commanded.get((source, j)) for j in range(k - 4, k)]
        if None not in answers:
            assert tuple(message.position) in answers, (k, source)
            checked[source] += 1
    # Not vacuous: each controller judged (on a loaded machine, the recorder may hold
    # few complete windows of some).
    assert len(checked) == len(laws), checked

    # Each swap's gap within the margin, where the machine kept the run in real time.
    print(f'swap gaps {gaps} steps, of which before the first command {gaps_before}')
    status = plant_statuses(record, ControllerStatus)[-1]
    for gap, before in zip(gaps, gaps_before, strict=True):
        problem = swap_gap_problem(gap, before, status)
        assert not problem, f'{problem}\n{plant.output()}'
