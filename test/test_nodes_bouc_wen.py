"""The plant node with the Bouc-Wen damper (config/bouc_wen.yaml): lockstep over DDS gives
the numbers of sus.simulation.simulate, the controller inverting the nominal map."""

import numpy as np
import pytest
from node_processes import series
from sensor_msgs.msg import JointState

from sus.config import config_dir, default_files, load_law, load_model, load_road
from sus.simulation import simulate
from sus.topics import COMMAND_TOPIC, ROAD_TOPIC, SUSPENSION_TOPIC

DURATION_S = 0.5
LAW = 'onoff_skyhook'
TOPICS = {SUSPENSION_TOPIC: JointState, COMMAND_TOPIC: JointState,
          ROAD_TOPIC: JointState}


@pytest.mark.timed
def test_lockstep_with_bouc_wen_matches_simulate(start_node, recorder):
    domain_id = 200
    bouc_wen = ('--params-file', str(config_dir() / 'bouc_wen.yaml'))
    record = recorder(domain_id, TOPICS)
    start_node('controller', domain_id, '-p', f'law:={LAW}', '-p', 'use_sim_time:=true',
               *bouc_wen)
    plant = start_node('plant', domain_id, '-p', 'mode:=lockstep',
                       '-p', f'duration_s:={DURATION_S}', *bouc_wen)
    record.wait_for_publishers({SUSPENSION_TOPIC, COMMAND_TOPIC})
    start_node('road', domain_id, '-p', 'profile:=roll_mode', '-p', 'use_sim_time:=true')
    assert record.spin_while(plant, timeout=60.0) == 0, plant.output()
    record.spin_until(lambda: False, 0.2)   # the last messages in flight

    model, options = load_model(default_files('vehicle', 'bouc_wen'))
    run = simulate(model, load_law(LAW, model.damper),
                   load_road('roll_mode', model.vehicle.axle_positions_m), DURATION_S,
                   **options)
    n = len(run.time_s)
    states, commands = (record.by_step(topic) for topic in (SUSPENSION_TOPIC,
                                                            COMMAND_TOPIC))
    errors = {
        'damper_force': np.max(np.abs(series(states, n, 'effort') - run['damper_force'])),
        'deflection_rate': np.max(np.abs(series(states, n, 'velocity')
                                         - run['deflection_rate'])),
        'current_A': np.max(np.abs(series(commands, n, 'position') - run.current_A)),
    }
    assert max(errors.values()) < 1e-9, errors
    assert np.max(np.abs(run['damper_force'])) > 1000.0  # the run moved the dampers
