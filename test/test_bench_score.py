"""The bench's judgement of a scenario from the plant's last loop status, without DDS."""

from pathlib import Path

from sus.bench.run import Outcome
from sus.bench.score import ScenarioScore, missed_thresholds, score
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


def test_a_figure_that_is_not_a_number_misses_every_threshold_on_it():
    nan = float('nan')
    result = ScenarioScore('a', {'cg_acceleration_rms_m_per_s2': nan, 'wk_rms_m_per_s2': 1.0},
                           {'cg_acceleration_rms_m_per_s2': 1.0, 'wk_rms_m_per_s2': nan})
    missed = missed_thresholds(result, {
        'cg_acceleration_rms_m_per_s2': {'max': 2.0, 'min_ratio': 0.5},
        'wk_rms_m_per_s2': {'max_ratio': 1.0}})
    assert missed == ['cg_acceleration_rms_m_per_s2 = nan, not a number to hold to max 2',
                      'cg_acceleration_rms_m_per_s2 / passive = nan, not a number to hold to '
                      'min_ratio 0.5',
                      'wk_rms_m_per_s2 / passive = nan, not a number to hold to max_ratio 1']
