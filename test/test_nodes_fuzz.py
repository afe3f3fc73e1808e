"""Fuzzed damper commands into a running plant: it keeps running and its state stays finite.

hypothesis draws JointState commands — names right, shuffled, short, unknown; currents of
any float, NaN and inf included, of any length; stamps at, near, before and far from the
plant's step — and publishes each while the plant runs in real time.
"""

import math

import pytest
from diagnostic_msgs.msg import DiagnosticArray
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from node_processes import next_plant_status
from sensor_msgs.msg import JointState

from sus.topics import (
    COMMAND_TOPIC,
    DIAGNOSTICS_TOPIC,
    SUSPENSION_TOPIC,
    WHEEL_TOPIC,
    LoopStatus,
)
from sus_plant import CORNERS

DOMAIN_ID = 112
EXAMPLES = 300
# A quarter of the usual rate (the least the plant takes): the command path is the same,
# and a plant that keeps its deadlines on a loaded machine reads every command sent.
RATE_HZ = 250.0
STEP_NS = round(1e9 / RATE_HZ)

names = st.one_of(
    st.just(list(CORNERS)),
    st.permutations(CORNERS).map(list),
    st.lists(st.sampled_from([*CORNERS, 'axle5_left', '']), max_size=10),
    st.lists(st.text(max_size=12), max_size=10))
floats = st.one_of(st.floats(0.0, 2.0), st.floats(allow_nan=True, allow_infinity=True))
values = st.one_of(st.lists(floats, min_size=8, max_size=8), st.lists(floats, max_size=12))
# Steps relative to the plant's, or absolute; some off the step grid.
stamps = st.one_of(
    st.tuples(st.just('relative'), st.integers(-20, 20), st.sampled_from([0, 0, 1, 499_999])),
    st.tuples(st.just('absolute'), st.integers(-2**31, 2**31 - 1), st.integers(0, 2**32 - 1)))
commands = st.fixed_dictionaries({
    'name': names, 'position': values,
    'effort': st.one_of(st.just([]), st.lists(floats, min_size=8, max_size=8), values),
    'stamp': stamps, 'frame_id': st.sampled_from(['', '/controller', '/intruder'])})


@pytest.mark.timed
def test_fuzzed_commands_keep_the_state_finite(start_node, recorder):
    record = recorder(DOMAIN_ID, {SUSPENSION_TOPIC: JointState,
                                  DIAGNOSTICS_TOPIC: DiagnosticArray})
    latest = {'step': 0}
    record.node.create_subscription(
        JointState, WHEEL_TOPIC,
        lambda m: latest.update(step=(m.header.stamp.sec * 10**9 + m.header.stamp.nanosec)
                                // STEP_NS), 10)
    publisher = record.node.create_publisher(JointState, COMMAND_TOPIC, 1000)
    rate = ('-p', f'plant.rate_hz:={RATE_HZ}')
    start_node('road', DOMAIN_ID, *rate)
    plant = start_node('plant', DOMAIN_ID, '-p', 'wait_for_controller:=false', *rate)
    record.wait_for_publishers([SUSPENSION_TOPIC, DIAGNOSTICS_TOPIC])
    assert record.spin_until(lambda: publisher.get_subscription_count() > 0, 30.0)
    assert record.spin_until(lambda: latest['step'] > 0, 30.0), plant.output()
    sent = 0

    @settings(max_examples=EXAMPLES, deadline=None, database=None,
              suppress_health_check=list(HealthCheck))
    @given(commands)
    def publish(command):
        nonlocal sent
        message = JointState(name=command['name'], position=command['position'],
                             effort=command['effort'])
        message.header.frame_id = command['frame_id']
        kind, first, second = command['stamp']
        if kind == 'relative':
            ns = max((latest['step'] + first) * STEP_NS + second, 0)
            message.header.stamp.sec, message.header.stamp.nanosec = divmod(ns, 10**9)
        else:
            message.header.stamp.sec, message.header.stamp.nanosec = first, second
        step = latest['step']
        publisher.publish(message)
        sent += 1
        # Paced by the plant: one command per step at most.
        record.spin_until(lambda: latest['step'] > step, 5.0)

    publish()
    loop = next_plant_status(record, LoopStatus)
    assert loop is not None and plant.process.poll() is None, plant.output()

    states = record.messages(SUSPENSION_TOPIC)
    assert len(states) > 0.9 * EXAMPLES   # a state per command sent, at least
    assert all(math.isfinite(x) for m in states for x in (*m.position, *m.velocity, *m.effort))
    # Not vacuous: most of the fuzz reached the plant. A plant late on a loaded machine
    # reads its commands in bursts, its reader keeping the newest 10 (86 % seen at 109
    # missed steps; 61 % in CI when paced by the clock at 1 kHz).
    assert 0.5 * sent <= loop.commands_received <= sent
    assert loop.commands_rejected > 0
