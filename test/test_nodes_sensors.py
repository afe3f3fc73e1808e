"""Sensor mode through the nodes in lockstep gives the numbers of simulate_on_sensors."""

import numpy as np
import pytest
from node_processes import series
from sensor_msgs.msg import JointState

from sus.config import load_estimator, load_law, load_model, load_road, load_sensors
from sus.simulation import simulate_on_sensors
from sus.topics import (
    BODY_TOPIC,
    COMMAND_TOPIC,
    SENSOR_TOPICS,
    SUSPENSION_TOPIC,
    WHEEL_TOPIC,
)
from sus_plant import Outputs
from sus_plant.sensors import SENSORS

DURATION_S = 0.5
ROAD = 'pitch_mode'
READINGS = {topic: sensor for sensor, topic in SENSOR_TOPICS.items()}
TOPICS = {topic: JointState for topic in
          (SUSPENSION_TOPIC, COMMAND_TOPIC, *READINGS)}


@pytest.mark.timed
@pytest.mark.parametrize('law,domain_id', [('onoff_skyhook', 205), ('continuous_skyhook', 206)])
def test_lockstep_on_sensors_matches_simulate_on_sensors(law, domain_id, start_node, recorder):
    record = recorder(domain_id, TOPICS)
    controller = start_node('controller', domain_id, '-p', f'law:={law}',
                            '-p', 'measurement:=sensors')
    plant = start_node('plant', domain_id, '-p', 'mode:=lockstep', '-p', 'publish_sensors:=true',
                       '-p', f'duration_s:={DURATION_S}')
    record.wait_for_publishers(set(TOPICS))
    # The controller reads the sensors alone: no subscription to the truth.
    deflection = SENSOR_TOPICS['deflection_sensor']
    assert record.spin_until(lambda: 'controller' in subscribers(record, deflection), 30.0)
    for topic in (SUSPENSION_TOPIC, BODY_TOPIC, WHEEL_TOPIC):
        assert 'controller' not in subscribers(record, topic), topic
    start_node('road', domain_id, '-p', f'profile:={ROAD}')
    assert record.spin_while(plant, timeout=60.0) == 0, plant.output() + controller.output()
    record.spin_until(lambda: False, 0.2)   # the last messages in flight
    assert 'command timeouts 0' in plant.output()

    model, options = load_model()
    sensors = load_sensors(1.0 / options['step_s'])
    run = simulate_on_sensors(model, load_law(law, model.damper),
                              load_road(ROAD, model.vehicle.axle_positions_m), DURATION_S,
                              sensors, load_estimator(options['step_s']), **options)
    n = len(run.time_s)
    recorded = {topic: record.by_step(topic) for topic in TOPICS}
    for topic, messages in recorded.items():
        assert sorted(messages) == list(range(n)), topic
    # Number for number: the same readings, the same estimates, the same commands.
    sensors.reset()   # read again along the run's outputs
    expected = [sensors.read(Outputs(**{name: values[k] for name, values in run.outputs.items()}))
                for k in range(n)]
    for topic, name in READINGS.items():
        np.testing.assert_array_equal(series(recorded[topic], n, 'position'),
                                      [reading[name] for reading in expected], err_msg=topic)
    commands = recorded[COMMAND_TOPIC]
    np.testing.assert_array_equal(series(commands, n, 'position'), run.current_A)
    np.testing.assert_array_equal(series(recorded[SUSPENSION_TOPIC], n, 'position'),
                                  run['deflection'])
    # The run moved and the sensors are not the truth.
    assert np.max(np.abs(run['deflection'])) > 1e-3
    assert run.current_A.std() > 0.1
    noise = series(recorded[deflection], n, 'position') - run['deflection']
    assert np.abs(noise - noise.mean()).max() > 1e-5
    assert set(READINGS.values()) == set(SENSORS)


def subscribers(record, topic):
    return {info.node_name for info in record.node.get_subscriptions_info_by_topic(topic)}



def test_bad_sensor_parameters_end_the_nodes(start_node):
    plant = start_node('plant', 207, '-p', 'publish_sensors:=true',
                       '-p', 'sensors.deflection_sensor.rate_hz:=300.0')
    controller = start_node('controller', 207, '-p', 'measurement:=sensors',
                            '-p', 'estimator.integrator_corner_hz:=-1.0')
    for process, key in ((plant, 'sensors.deflection_sensor.rate_hz'),
                         (controller, 'estimator.integrator_corner_hz')):
        assert process.wait(30.0) == 2
        [line] = [line for line in process.output().splitlines() if 'error' in line]
        assert f'error: (command line): {key}' in line, line
