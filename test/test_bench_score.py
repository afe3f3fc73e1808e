"""The bench's judgement of a scenario from the plant's statuses, without DDS: the last
ones in its bag, and those that end a run early."""

from dataclasses import replace
from pathlib import Path

import pytest

from sus.bench.run import POLL_S, Outcome
from sus.bench.score import ScenarioScore, missed_thresholds, score
from sus.topics import ERROR, OK, WARN, LoopStatus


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


# A controller that went on sending NaN: the plant in fail-safe, each lockstep step waiting
# command_timeout_s for a valid command.
FAIL_SAFE = ("fail-safe 0 A since step {since}: commands from '/acme' rejected (current 3 is "
             "nan) for more than 3 steps (newest answers step {answered})")


def plant_diagnostics(sim_time_s, since=None):
    """The plant's /diagnostics as the bench reads them: its loop and controller statuses,
    the fail-safe engaged since step ``since`` (None: off)."""
    from types import SimpleNamespace as Message

    def status(kind, message, values):
        return Message(name=f'plant: {kind}', level=ERROR if since is not None else OK,
                       message=message,
                       values=[Message(key=key, value=value) for key, value in values.items()])

    engaged = since is not None
    return Message(status=[
        status('loop', 'ok', {'sim time [s]': f'{sim_time_s:g}'}),
        status('controller', FAIL_SAFE.format(since=since, answered=since - 1) if engaged
               else 'following /acme',
               {'fail-safe': 'engaged' if engaged else 'off',
                'fail-safe since step': str(since) if engaged else ''})])


def supervise(monkeypatch, diagnostics, max_fail_safe_s, wall_limit_s=120.0, mode='lockstep'):
    """(problems, wall time [s] at the end) of sus.bench.run._supervise over a ``mode`` run
    whose processes run on and whose plant publishes ``diagnostics`` ([(wall time [s],
    message)]), on a clock of its own that each of the bench's waits advances."""
    from types import SimpleNamespace

    from sus.bench import run
    from sus.bench.suite import Scenario, Suite
    from sus.diagnostics import StatusWatcher

    clock = SimpleNamespace(now=0.0)
    monkeypatch.setattr(run, 'time', SimpleNamespace(monotonic=lambda: clock.now))

    class Watch(run._PlantWatch):
        def __init__(self):   # no ROS: the plant's diagnostics come from the list
            self.watcher, self.fail_safe = StatusWatcher(), None
            self.first_clock, self.clock = 0.0, None
            self.pending = list(diagnostics)

        def spin(self, duration_s):
            clock.now += duration_s
            while self.pending and self.pending[0][0] <= clock.now:
                self.on_diagnostics(self.pending.pop(0)[1])

    running = SimpleNamespace(poll=lambda: None)
    suite = Suite('s', Path('s.yaml'), 'lockstep', [], wall_limit_s=wall_limit_s,
                  max_fail_safe_s=max_fail_safe_s)
    problems = run._supervise(dict.fromkeys(('plant', 'controller', 'road', 'recorder'),
                                            running),
                              Watch(), suite, Scenario('pitch', 'pitch_mode', 1.5), mode, 0.0,
                              None, None)
    return problems, clock.now


def test_a_scenario_in_fail_safe_without_a_valid_command_ends_at_its_bound(monkeypatch):
    # Tripped at step 200, then a step a second (the plant's reports at 1 Hz); the bench
    # looks every POLL_S, and learns of the trip at 0.2 s.
    diagnostics = [(0.2 + s, plant_diagnostics(0.2 + s / 1000, since=200)) for s in range(60)]
    problems, end_s = supervise(monkeypatch, diagnostics, max_fail_safe_s=2.0)
    assert problems == ['in fail-safe for more than max_fail_safe_s (2 s) without a valid '
                        'command (' + FAIL_SAFE.format(since=200, answered=199) + ')']
    assert 0.2 + 2.0 < end_s <= 0.2 + 2.0 + POLL_S + 1e-6


def test_a_fail_safe_that_ended_does_not_count_towards_the_next(monkeypatch):
    diagnostics = [(0.2, plant_diagnostics(0.2, since=200)),
                   (1.6, plant_diagnostics(0.5)),   # control resumed
                   *((2.6 + s, plant_diagnostics(0.6, since=600)) for s in range(60))]
    problems, end_s = supervise(monkeypatch, diagnostics, max_fail_safe_s=2.0)
    assert problems[0].endswith('(' + FAIL_SAFE.format(since=600, answered=599) + ')')
    assert 2.6 + 2.0 < end_s <= 2.6 + 2.0 + POLL_S + 1e-6


@pytest.mark.parametrize('since, mode', [(None, 'lockstep'), (200, 'realtime')])
def test_a_run_not_held_up_by_a_fail_safe_runs_to_its_wall_limit(monkeypatch, since, mode):
    """Never in fail-safe; or in real time, where a run in fail-safe takes its duration."""
    diagnostics = [(0.2 + s, plant_diagnostics(0.2, since)) for s in range(60)]
    problems, end_s = supervise(monkeypatch, diagnostics, max_fail_safe_s=2.0,
                                wall_limit_s=30.0, mode=mode)
    assert problems == ['not finished within wall_limit_s (30 s); reached 0.200 of 1.5 s']


def cut_short_outcome(simulated_s, duration_s=1.5):
    """A lockstep run of ``duration_s`` whose recording reaches ``simulated_s``, ended in
    fail-safe from step 200 on by the bench."""
    from sus.topics import ControllerStatus

    loop = LoopStatus('plant', ERROR, '', steps=312, latency_us=(300.0, 500.0, 900.0),
                      commands_in_time_percent=64.0, commands_rejected=112,
                      command_timeouts=112, road_samples_late=0, last_rejection='')
    status = ControllerStatus('plant', ERROR, FAIL_SAFE.format(since=200, answered=199),
                              fail_safe='engaged', fail_safe_since_step=200,
                              fail_safe_events=1, last_fail_safe=None)
    return Outcome('pitch', Path('bag'), 'lockstep', 9.0,
                   ['in fail-safe for more than max_fail_safe_s (2 s) without a valid command'],
                   loop=loop, controller_status=status, duration_s=duration_s,
                   simulated_s=simulated_s)


def test_the_figures_of_a_run_cut_short_are_not_compared_with_passive():
    whole, short = cut_short_outcome(1.5), cut_short_outcome(0.312)
    assert whole.cut_short_at_s is None and short.cut_short_at_s == 0.312
    result = score(short, {}, {})
    # Its ride figures (here given) are of 0.312 s of the road, passive's of all 1.5 s.
    result.values['cg_acceleration_rms_m_per_s2'] = 2.097
    result.reference['cg_acceleration_rms_m_per_s2'] = 1.0
    assert result.cut_short_at_s == 0.312 and result.ratio('cg_acceleration_rms_m_per_s2') is None
    assert ScenarioScore('a', {'cg_acceleration_rms_m_per_s2': 2.097},
                         {'cg_acceleration_rms_m_per_s2': 1.0},
                         duration_s=1.5).ratio('cg_acceleration_rms_m_per_s2') == 2.097


def test_the_scorecard_and_its_line_say_where_a_run_was_cut_short():
    from types import SimpleNamespace

    from sus.bench.report import markdown, scorecard
    from sus.cli.bench import summary_line

    outcome = cut_short_outcome(0.312)
    result = score(outcome, {'cg_acceleration_rms_m_per_s2': 1.0}, {})
    result.values['cg_acceleration_rms_m_per_s2'] = 2.097
    card = scorecard(SimpleNamespace(name='s', path=Path('s.yaml'), mode='lockstep'),
                     SimpleNamespace(label='evil'), [result], [outcome], {})
    entry = card['scenarios']['pitch']
    assert entry['cut_short_at_s'] == 0.312 and entry['ratio_to_passive'] == {}
    assert summary_line('pitch', entry) == (
        'pitch: FAIL, cut short at 0.312 of 1.5 s (in fail-safe for more than max_fail_safe_s '
        '(2 s) without a valid command; 112 commands rejected by the plant; 1 fail-safe events '
        '(engaged from step 200 to the end))')
    text = markdown(card)
    assert '| pitch | FAIL | cut short at 0.312 of 1.5 s |' in text
    assert ('9.0 s wall time. The run was cut short at 0.312 of 1.5 s: its ride figures are '
            "of that part of the road, not compared with passive's.") in text
    assert '| CG acceleration rms | m/s² | 2.097 | 1 | — |' in text


def test_a_fail_safe_event_is_told_by_what_the_plant_said_of_it():
    outcome = cut_short_outcome(1.5)
    outcome.problems = []
    outcome.controller_status = replace(outcome.controller_status, fail_safe='off',
                                        last_fail_safe='steps 200..311: no command')
    assert '1 fail-safe events (last: steps 200..311: no command)' in score(outcome, {},
                                                                          {}).problems
    outcome.controller_status = replace(outcome.controller_status, last_fail_safe=None)
    assert '1 fail-safe events' in score(outcome, {}, {}).problems   # nothing said: no aside


@pytest.fixture(scope='module')
def run_bag(model_and_options, tmp_path_factory):
    """A bag of 0.2 s of the pitch mode described as the run ``20261221T064500-3fa2c1``'s."""
    from sus.bag.describe import describe
    from sus.bag.offline import write_run_bag
    from sus.config import load_law, load_road
    from sus.simulation import simulate

    model, options = model_and_options
    road = load_road('pitch_mode', model.vehicle.axle_positions_m)
    run = simulate(model, load_law('passive', model.damper), road, 0.2, **options)
    path = tmp_path_factory.mktemp('bench') / 'pitch'
    write_run_bag(run, path, describe('lockstep', 'pitch_mode', controllers=['passive'],
                                      run_id='20261221T064500-3fa2c1'), law='passive')
    return path


def test_a_bag_of_another_run_is_never_scored(run_bag):
    """A bag an earlier run left where this one's recorder was refused: not its figures."""
    from sus.bench.run import _read_bag

    outcome = Outcome('pitch', run_bag, 'lockstep', 1.0, run_id='20261224T210000-aaaaaa')
    _read_bag(outcome, 0.2)
    assert outcome.problems == [f"no usable recording: {run_bag} is another run's (run_id "
                                f"20261221T064500-3fa2c1, this run's 20261224T210000-aaaaaa)"]
    assert outcome.recording is None and outcome.loop is None and outcome.commands == 0
    result = score(outcome, {'cg_acceleration_rms_m_per_s2': 1.0}, {})
    assert not result.passed and 'cg_acceleration_rms_m_per_s2' not in result.values


def test_a_bag_of_the_run_itself_is_read(run_bag):
    from sus.bench.run import _read_bag

    outcome = Outcome('pitch', run_bag, 'lockstep', 1.0, run_id='20261221T064500-3fa2c1')
    _read_bag(outcome, 0.2)
    assert not [p for p in outcome.problems if 'another run' in p], outcome.problems
    assert outcome.recording is not None and outcome.commands == 201
    assert outcome.simulated_s == pytest.approx(0.2)
