"""The bench's judgement of a scenario from the plant's last loop status, without DDS."""

from pathlib import Path

from sus.bench.run import Outcome
from sus.bench.score import score
from sus.topics import OK, WARN, LoopStatus


def outcome(road_samples_late):
    loop = LoopStatus('plant', WARN if road_samples_late else OK, '', steps=1000,
                      latency_us=(300.0, 500.0, 900.0), commands_in_time_percent=100.0,
                      commands_rejected=0, command_timeouts=0,
                      road_samples_late=road_samples_late)
    return Outcome('pitch', Path('bag'), 'realtime', 1.0, loop=loop)


def test_a_scenario_the_road_was_late_for_fails_with_the_reason():
    result = score(outcome(road_samples_late=7), {}, {})
    assert not result.passed
    assert result.values['road_samples_late'] == 7
    assert result.problems == ['7 road samples late: the plant stepped on a stale road']


def test_a_scenario_the_road_kept_up_with_passes():
    result = score(outcome(road_samples_late=0), {}, {})
    assert result.passed and result.values['road_samples_late'] == 0
