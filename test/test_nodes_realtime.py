"""A real-time run over DDS: rates, message contents, diagnostics, two controllers at once."""

import math
import re

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticArray
from nav_msgs.msg import Odometry
from node_processes import plant_statuses
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import Imu, JointState

from sus.topics import (
    BODY_FRAME,
    BODY_TOPIC,
    CLOCK_TOPIC,
    COMMAND_TOPIC,
    DIAGNOSTICS_TOPIC,
    IMU_TOPIC,
    ODOMETRY_FRAME,
    ODOMETRY_TOPIC,
    SUSPENSION_TOPIC,
    WARN,
    WHEEL_TOPIC,
    LoopStatus,
    resolved,
)
from sus_plant import CORNERS

DOMAIN_ID = 131
# The plant's log line at its end: what it published, as "topic count, topic count, ...".
PUBLISHED = re.compile(r'\[plant\]: published \d+ messages on \d+ topics: (.*)')
DURATION_S = 4.0
STATES = (SUSPENSION_TOPIC, BODY_TOPIC, WHEEL_TOPIC)
SHADOW_COMMAND_TOPIC = f'shadow/{COMMAND_TOPIC}'
TOPICS = {
    **{topic: JointState for topic in STATES},
    IMU_TOPIC: Imu,
    ODOMETRY_TOPIC: Odometry,
    CLOCK_TOPIC: Clock,
    COMMAND_TOPIC: JointState,
    SHADOW_COMMAND_TOPIC: JointState,
    DIAGNOSTICS_TOPIC: DiagnosticArray,
}


@pytest.mark.timed
def test_realtime_run(start_node, recorder):
    record = recorder(DOMAIN_ID, TOPICS)
    start_node('controller', DOMAIN_ID, '-p', 'law:=continuous_skyhook')
    start_node('controller', DOMAIN_ID, '-r', '__node:=shadow', '-p', 'law:=groundhook',
               '-r', f'{COMMAND_TOPIC}:={SHADOW_COMMAND_TOPIC}')
    plant = start_node('plant', DOMAIN_ID, '-p', 'mode:=realtime',
                       '-p', f'duration_s:={DURATION_S}')
    record.wait_for_publishers(set(TOPICS) - {DIAGNOSTICS_TOPIC})
    start_node('road', DOMAIN_ID, '-p', 'profile:=roll_mode')
    assert record.spin_while(plant, timeout=60.0) == 0, plant.output()
    record.wait_for_all_published('plant', [IMU_TOPIC, ODOMETRY_TOPIC])

    n = round(DURATION_S * 1000) + 1
    # Counted by the plant: one message per step on each of its topics.
    report = PUBLISHED.search(plant.output()).group(1)
    published = {topic: int(count) for topic, count in
                 (pair.rsplit(' ', 1) for pair in report.split(', '))}
    for topic in (*STATES, IMU_TOPIC, ODOMETRY_TOPIC):
        assert n - 1 <= published[resolved(topic)] <= n + 1, (topic, published)
    # /clock every 10th step (plant.clock_period_steps), t_0 also every 100 ms of the
    # handshake.
    ticks = (n - 1) // 10 + 1
    assert ticks <= published[CLOCK_TOPIC] <= ticks + 100, published
    # Received in this process, at ordinary priority beside three real-time nodes, which
    # can leave it too little CPU for a while: it misses newest-only states then (CI saw
    # 1 640 of 4 001), but never gets more than was published.
    for topic in (*STATES, IMU_TOPIC, ODOMETRY_TOPIC, CLOCK_TOPIC, COMMAND_TOPIC):
        assert 0 < len(record.arrivals[topic]) <= 1.05 * n, (topic, len(record.arrivals[topic]))

    for topic in STATES:
        messages = record.messages(topic)
        assert all(list(m.name) == list(CORNERS) for m in messages)
        stamps = np.array([m.header.stamp.sec * 10**9 + m.header.stamp.nanosec for m in messages])
        assert np.all(stamps % 1_000_000 == 0) and np.all(np.diff(stamps) >= 0)
        assert np.all(np.isfinite([m.position for m in messages]))
    suspension = record.messages(SUSPENSION_TOPIC)
    assert all(len(m.effort) == 8 for m in suspension)
    assert max(abs(x) for m in suspension for x in m.position) > 1e-3   # the road moves it

    imu = record.messages(IMU_TOPIC)
    assert all(m.header.frame_id == BODY_FRAME for m in imu)
    specific_force = np.array([[m.linear_acceleration.x, m.linear_acceleration.y,
                                m.linear_acceleration.z] for m in imu])
    assert abs(np.mean(specific_force[:, 2]) - 9.80665) < 0.5       # gravity included
    quaternion_norm = [math.hypot(m.orientation.w, m.orientation.x, m.orientation.y,
                                  m.orientation.z) for m in imu]
    assert np.allclose(quaternion_norm, 1.0)
    odometry = record.messages(ODOMETRY_TOPIC)
    assert odometry[-1].header.frame_id == ODOMETRY_FRAME
    assert odometry[-1].child_frame_id == BODY_FRAME
    # The roll mode excites roll: a roll rate is seen about x.
    assert max(abs(m.twist.twist.angular.x) for m in odometry) > 1e-3

    for topic in (COMMAND_TOPIC, SHADOW_COMMAND_TOPIC):
        commands = record.messages(topic)
        assert len(commands) > 0.5 * n, topic
        assert all(0.0 <= i <= 2.0 for m in commands for i in m.position)
        assert all(len(m.effort) == 8 for m in commands)
        # Each answers a state: stamped with a step of the run, in order.
        stamps = np.array([m.header.stamp.sec * 10**9 + m.header.stamp.nanosec
                           for m in commands])
        assert np.all(stamps % 1_000_000 == 0) and np.all(np.diff(stamps) > 0), topic
        assert 0 <= stamps[0] and stamps[-1] <= (n - 1) * 1_000_000, topic

    statuses = plant_statuses(record, LoopStatus)
    assert len(statuses) >= 2
    loop = statuses[-1]
    assert loop.mode == 'realtime'
    assert loop.steps == n - 1
    assert loop.commands_rejected == 0
    # How many answers came in time is the machine's to say (benchmarks/realtime.py); the
    # plant's account of it must hold on any machine: at most one command per state, and
    # a WARN that names the missed steps whenever there were any.
    assert 0 < loop.commands_received <= n
    for value in (loop.lateness_us, loop.overruns, loop.latency_us,
                  loop.commands_in_time_percent):
        assert value is not None, loop
    assert (f'{loop.missed_steps} missed steps' in loop.message) == (loop.missed_steps > 0)
    assert (loop.level == WARN) == (loop.message != 'ok'), loop
    # Paced by the clock: the steps took that long in wall time.
    assert abs(loop.wall_time_s - loop.steps / 1000) < 0.1, loop
