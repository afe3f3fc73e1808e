"""Lockstep over real DDS gives the numbers of sus.simulation.simulate, to 1e-9."""

import math

import numpy as np
import pytest
from nav_msgs.msg import Odometry
from node_processes import series
from sensor_msgs.msg import JointState

from sus.config import load_law, load_model, load_road
from sus.simulation import simulate
from sus.topics import (
    BODY_TOPIC,
    COMMAND_TOPIC,
    ODOMETRY_TOPIC,
    ROAD_TOPIC,
    SUSPENSION_TOPIC,
    WHEEL_TOPIC,
)

DURATION_S = 1.0
ROAD = 'pitch_mode'
TOPICS = {
    SUSPENSION_TOPIC: JointState,
    BODY_TOPIC: JointState,
    WHEEL_TOPIC: JointState,
    ODOMETRY_TOPIC: Odometry,
    COMMAND_TOPIC: JointState,
    ROAD_TOPIC: JointState,   # compared from the first sample the recorder gets
}
# (topic, JointState field, simulate output) for every per-corner state recorded.
CORNER_STATES = [
    (SUSPENSION_TOPIC, 'position', 'deflection'),
    (SUSPENSION_TOPIC, 'velocity', 'deflection_rate'),
    (SUSPENSION_TOPIC, 'effort', 'damper_force'),
    (BODY_TOPIC, 'position', 'corner_position'),
    (BODY_TOPIC, 'velocity', 'corner_velocity'),
    (BODY_TOPIC, 'effort', 'corner_acceleration'),
    (WHEEL_TOPIC, 'position', 'wheel_position'),
    (WHEEL_TOPIC, 'velocity', 'wheel_velocity'),
    (WHEEL_TOPIC, 'effort', 'tyre_force'),
]


def body_states(odometry):
    """The core's (z, theta, phi) and their rates from a REP 103 Odometry message."""
    q = odometry.pose.pose.orientation
    roll = math.atan2(2.0 * (q.w * q.x + q.y * q.z), 1.0 - 2.0 * (q.x * q.x + q.y * q.y))
    pitch = math.asin(2.0 * (q.w * q.y - q.z * q.x))
    up = (-math.sin(pitch), math.cos(pitch) * math.sin(roll), math.cos(pitch) * math.cos(roll))
    linear, angular = odometry.twist.twist.linear, odometry.twist.twist.angular
    heave_rate = linear.x * up[0] + linear.y * up[1] + linear.z * up[2]
    return ([odometry.pose.pose.position.z, -pitch, roll],
            [heave_rate, -angular.y / math.cos(roll), angular.x])


@pytest.mark.timed
@pytest.mark.parametrize('law,domain_id', [('passive', 121), ('onoff_skyhook', 122),
                                           ('continuous_skyhook', 123), ('sh_add', 195),
                                           ('lqr', 196)])
def test_lockstep_matches_simulate(law, domain_id, start_node, recorder):
    record = recorder(domain_id, TOPICS)
    start_node('controller', domain_id, '-p', f'law:={law}', '-p', 'use_sim_time:=true')
    plant = start_node('plant', domain_id, '-p', 'mode:=lockstep',
                       '-p', f'duration_s:={DURATION_S}')
    # The plant waits for the road to start: start it once the recorder sees everyone.
    record.wait_for_publishers(set(TOPICS) - {ROAD_TOPIC})
    start_node('road', domain_id, '-p', f'profile:={ROAD}', '-p', 'use_sim_time:=true')
    assert record.spin_while(plant, timeout=60.0) == 0, plant.output()
    record.spin_until(lambda: False, 0.2)   # the last messages in flight

    model, options = load_model()
    run = simulate(model, load_law(law, model.damper, vehicle=model.vehicle),
                   load_road(ROAD, model.vehicle.axle_positions_m), DURATION_S, **options)
    n = len(run.time_s)
    recorded = {topic: record.by_step(topic) for topic in TOPICS}
    road = recorded.pop(ROAD_TOPIC)
    for topic, messages in recorded.items():
        missing = sorted(set(range(n)) - set(messages))
        assert not missing, f'{topic}: {len(missing)} steps missing: {missing[:5]}..{missing[-5:]}'
    assert 'command timeouts 0' in plant.output()

    errors = {name: np.max(np.abs(series(recorded[topic], n, field) - run[name]))
              for topic, field, name in CORNER_STATES}
    commands = recorded[COMMAND_TOPIC]
    errors['current_A'] = np.max(np.abs(series(commands, n, 'position') - run.current_A))
    errors['force_N'] = np.max(np.abs(series(commands, n, 'effort') - run.force_N))
    road_steps = sorted(k for k in road if k < n)
    if road_steps:
        errors['road_m'] = np.max(np.abs(np.array([list(road[k].position) for k in road_steps])
                                         - run.road_m[road_steps]))
    body = [body_states(recorded[ODOMETRY_TOPIC][k]) for k in range(n)]
    errors['body_position'] = np.max(np.abs(np.array([b[0] for b in body])
                                            - run['body_position']))
    errors['body_velocity'] = np.max(np.abs(np.array([b[1] for b in body])
                                            - run['body_velocity']))
    assert max(errors.values()) < 1e-9, errors
    # The run moved: a comparison of zeros would prove nothing.
    assert np.max(np.abs(run['deflection'])) > 1e-3
