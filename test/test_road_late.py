"""A road that stops answering during a real-time run is not silent: the plant holds its last
sample, and its loop status turns WARN, naming the road samples late."""

import signal
import time

import pytest
from diagnostic_msgs.msg import DiagnosticArray
from node_processes import plant_statuses

from sus.topics import DIAGNOSTICS_TOPIC, WARN, LoopStatus

DOMAIN_ID = 179
DURATION_S = 5.0
STOPPED_S = 0.5
# config/vehicle.yaml and nodes.yaml: a tick's 10 steps and lead_steps, the most the road is
# ahead when it stops.
AHEAD_STEPS = 20


@pytest.mark.timed
def test_a_stopped_road_turns_the_loop_status_to_warn(start_node, recorder):
    record = recorder(DOMAIN_ID, {DIAGNOSTICS_TOPIC: DiagnosticArray})
    start_node('controller', DOMAIN_ID)
    plant = start_node('plant', DOMAIN_ID, '-p', 'mode:=realtime',
                       '-p', f'duration_s:={DURATION_S}')
    road = start_node('road', DOMAIN_ID)
    # The plant's first status of the run: it is stepping in real time.
    assert record.spin_until(lambda: any(status.steps for status in plant_statuses(
        record, LoopStatus)), 30.0), plant.output()

    road.process.send_signal(signal.SIGSTOP)
    try:
        time.sleep(STOPPED_S)
    finally:
        road.process.send_signal(signal.SIGCONT)
    assert record.spin_while(plant, timeout=30.0) == 0, plant.output()

    statuses = plant_statuses(record, LoopStatus)
    warned = [status for status in statuses if status.window_road_samples_late]
    assert warned, statuses
    for status in warned:
        assert status.level == WARN
        assert f'{status.window_road_samples_late} road samples late' in status.message
    # Every step of the stop but the lead the plant held was late.
    late = sum(status.window_road_samples_late for status in statuses)
    assert late >= 0.8 * (STOPPED_S * 1000 - AHEAD_STEPS), statuses
    assert statuses[-1].road_samples_late >= late
