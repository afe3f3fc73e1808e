"""sus bench: suites, scoring, and controllers benched through the nodes — the project's
three, one written from docs/topics.md alone, and broken ones that must be caught."""

import json
import math
import os
import subprocess
import sys
from pathlib import Path

import pytest
from node_processes import ros_environment

from sus.bench.score import ScenarioScore, missed_thresholds, overall
from sus.bench.suite import load_suite
from sus.config import ConfigError

ACME = Path(__file__).parent / 'acme_ride' / 'skyhook.py'
SUITE = """\
mode: lockstep
command_timeout_s: 5.0
wall_limit_s: 150.0
start_timeout_s: 60.0
thresholds:
  deadline_misses: {max: 0}
scenarios:
  pitch:
    road: pitch_mode
    duration_s: 1.0
"""


def bench(domain_id, tmp_path, *words, suite=SUITE, timeout=300):
    return benched(start_bench(domain_id, tmp_path, *words, suite=suite), timeout)


def start_bench(domain_id, tmp_path, *words, suite=SUITE):
    """sus bench of ``suite`` into ``tmp_path``/out on ``domain_id``, started."""
    path = tmp_path / 'suite.yaml'
    path.write_text(suite)
    return subprocess.Popen([sys.executable, '-m', 'sus.cli.main', 'bench', '--suite', str(path),
                             '--out', str(tmp_path / 'out'), '--json', '--quiet', *words],
                            env=ros_environment(domain_id), stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)


def benched(process, timeout=300):
    """(the CompletedProcess of the sus bench ``process``, its scorecard or None)."""
    try:
        stdout, stderr = process.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        process.kill()
        raise
    result = subprocess.CompletedProcess(process.args, process.returncode, stdout, stderr)
    # A scorecard, whatever it says, is all of stdout (a DDS error once came before it).
    scored = result.returncode in (0, 1)
    assert scored == result.stdout.startswith('{'), result.stdout + result.stderr
    return result, json.loads(result.stdout) if scored else None


# A stalled controller never finishes: a short wall-clock limit ends it.
STALL_SUITE = SUITE.replace('wall_limit_s: 150.0', 'wall_limit_s: 10.0')
# With rejected commands the run goes on, each step after a short timeout, as long as the
# bench lets the plant stay in fail-safe.
NAN_SUITE = SUITE.replace('command_timeout_s: 5.0',
                          'command_timeout_s: 0.005\nmax_fail_safe_s: 60.0')
# Each of those steps waits a second, the default suites' timeout: the bench ends the run.
FAIL_SAFE_SUITE = SUITE.replace('command_timeout_s: 5.0',
                                'command_timeout_s: 1.0\nmax_fail_safe_s: 2.0')


# Suites -------------------------------------------------------------------------------

def test_the_shipped_suites_load():
    quick, default = load_suite('quick'), load_suite('default')
    assert quick.mode == 'lockstep' and [s.name for s in quick.scenarios] == ['pitch', 'bump']
    assert quick.max_fail_safe_s == default.max_fail_safe_s == 5.0
    roads = {s.road for s in default.scenarios}
    assert {'pitch_mode', 'roll_mode', 'step', 'iso8608', 'bump'} <= roads
    classes = {s.road_params.get('road_class') for s in default.scenarios if s.road == 'iso8608'}
    assert classes == {'B', 'C', 'D'}
    assert default.budget.scenario.name == 'paper_pitch'
    assert default.budget.cpu_shares and default.budget.compute_delays_s


@pytest.mark.parametrize('text, key', [
    ('mode: lockstep\nscenario: {}\n', 'scenario'),
    ('scenarios: {a: {road: pitch_mode, duration: 1}}\n', 'scenarios.a.duration'),
    ('scenarios: {a: {road: moon, duration_s: 1}}\n', 'scenarios.a.road'),
    ('scenarios: {a: {road: pitch_mode, duration_s: -1}}\n', 'scenarios.a.duration_s'),
    ('scenarios: {a: {road: iso8608, duration_s: 1, road_params: {road_class: Z}}}\n',
     'scenarios.a.road_params'),
    ('scenarios: {a: {road: step, duration_s: 1}}\nthresholds: {speed: {max: 1}}\n',
     'thresholds.speed'),
    ('scenarios: {a: {road: step, duration_s: 1}}\n'
     'thresholds: {wk_rms_m_per_s2: {below: 1}}\n', 'thresholds.wk_rms_m_per_s2.below'),
    ('scenarios: {a: {road: step, duration_s: 1}}\nmode: fast\n', 'mode'),
    ('scenarios: {a: {road: step, duration_s: 1}}\nmax_fail_safe_s: 0\n', 'max_fail_safe_s'),
    ('scenarios: {a: {road: step, duration_s: 1}}\nbudget: {scenario: b, cpu_shares: [0.5]}\n',
     'budget.scenario'),
    ('scenarios: {a: {road: step, duration_s: 1}}\nbudget: {scenario: a, cpu_shares: [2]}\n',
     'budget.cpu_shares'),
])
def test_a_bad_suite_key_is_named_with_its_file(tmp_path, text, key):
    path = tmp_path / 'mine.yaml'
    path.write_text(text)
    with pytest.raises(ConfigError, match=f'{path}: {key}:'):
        load_suite(path)


def test_whole_road_parameters_become_floats_for_the_road_node(tmp_path):
    path = tmp_path / 'mine.yaml'
    path.write_text('scenarios: {a: {road: iso8608, duration_s: 1, '
                    'road_params: {speed_m_per_s: 20, seed: 3, road_class: D}}}\n')
    params = load_suite(path).scenarios[0].road_params
    assert params == {'speed_m_per_s': 20.0, 'seed': 3, 'road_class': 'D'}
    assert isinstance(params['speed_m_per_s'], float) and isinstance(params['seed'], int)


# Scoring --------------------------------------------------------------------------------

def test_thresholds_bound_values_and_ratios_and_skip_what_is_not_measured():
    result = ScenarioScore('a', {'cg_acceleration_rms_m_per_s2': 1.2, 'deadline_misses': 2},
                           {'cg_acceleration_rms_m_per_s2': 1.0})
    missed = missed_thresholds(result, {
        'cg_acceleration_rms_m_per_s2': {'max_ratio': 1.1, 'max': 2.0},
        'deadline_misses': {'max': 0},
        'absorbed_power_W': {'max': 6.0}})
    assert missed == ['cg_acceleration_rms_m_per_s2 / passive = 1.2, above max_ratio 1.1',
                      'deadline_misses = 2, above max 0']
    assert missed_thresholds(result, {'cg_acceleration_rms_m_per_s2': {'min_ratio': 1.0}}) == []


def test_overall_is_the_geometric_mean_ratio_and_the_worst_timing():
    scores = [ScenarioScore('a', {'cg_acceleration_rms_m_per_s2': 2.0, 'latency_p99_us': 10.0,
                                  'commands_in_time_percent': 100.0},
                            {'cg_acceleration_rms_m_per_s2': 1.0}),
              ScenarioScore('b', {'cg_acceleration_rms_m_per_s2': 0.5, 'latency_p99_us': 30.0,
                                  'commands_in_time_percent': 90.0},
                            {'cg_acceleration_rms_m_per_s2': 1.0}),
              ScenarioScore('c', {'cg_acceleration_rms_m_per_s2': 9.0}, {}, ['crashed'])]
    result = overall(scores)
    assert result['cg_acceleration_rms_m_per_s2'] == pytest.approx(1.0)
    assert result['latency_p99_us'] == 30.0 and result['commands_in_time_percent'] == 90.0


# Through the nodes ----------------------------------------------------------------------

@pytest.fixture(scope='module')
def laws(tmp_path_factory):
    """Scorecards of the project's three controllers of the paper, on the same suite."""
    # At once, each on its domain: a lockstep run's results do not depend on its timing.
    started = {law: start_bench(domain_id, tmp_path_factory.mktemp(law), '--law', law)
               for domain_id, law in zip((20, 21, 22),
                                         ('passive', 'onoff_skyhook', 'continuous_skyhook'),
                                         strict=True)}
    cards = {}
    for law, process in started.items():
        result, card = benched(process)
        assert card is not None, result.stdout + result.stderr
        cards[law] = (result.returncode, card)
    return cards


@pytest.mark.timed
def test_the_benched_laws_order_as_the_core_predicts(laws):
    ratios = {}
    for law, (code, card) in laws.items():
        assert code == 0 and card['passed'], card['scenarios']
        ratios[law] = card['scenarios']['pitch']['ratio_to_passive']
    # Lockstep equals the offline run: passive is its own reference to rounding.
    assert ratios['passive']['cg_acceleration_rms_m_per_s2'] == pytest.approx(1.0, abs=1e-9)
    for key in ('cg_acceleration_rms_m_per_s2', 'wk_rms_m_per_s2'):
        assert (ratios['continuous_skyhook'][key] < ratios['onoff_skyhook'][key]
                < ratios['passive'][key]), key


@pytest.mark.timed
def test_the_scorecard_holds_every_measured_row_and_its_files(laws):
    _, card = laws['continuous_skyhook']
    values = card['scenarios']['pitch']['values']
    for key in ('cg_acceleration_rms_m_per_s2', 'wk_rms_m_per_s2', 'vdv_m_per_s1_75',
                'pitch_rms_rad', 'ntf_range', 'suspension_travel_max_m', 'latency_p50_us',
                'latency_p99_us', 'deadline_misses', 'fail_safe_events'):
        assert math.isfinite(values[key]), key
    assert values['commands_in_time_percent'] == 100.0 and values['fail_safe_events'] == 0
    out = Path(card['scenarios']['pitch']['bag']).parents[1]
    assert (out / 'scorecard.md').read_text().startswith('# Bench: continuous_skyhook')
    assert (out / 'ratios.png').stat().st_size > 0 and (out / 'pitch_time.png').is_file()


@pytest.mark.timed
def test_a_controller_written_from_the_topic_contract_is_benched(tmp_path):
    result, card = bench(23, tmp_path, '--controller', f'{sys.executable} {ACME}')
    assert result.returncode == 0, result.stdout + result.stderr
    pitch = card['scenarios']['pitch']
    assert card['controller'].endswith('skyhook.py') and pitch['passed']
    assert pitch['values']['commands_rejected'] == 0
    assert pitch['ratio_to_passive']['cg_acceleration_rms_m_per_s2'] < 1.0


@pytest.mark.timed
def test_a_controller_sending_nan_is_caught_and_failed(tmp_path):
    result, card = bench(24, tmp_path, '--controller', f'{sys.executable} {ACME} --nan-after 0.3',
                         suite=NAN_SUITE)
    assert result.returncode == 1, result.stdout + result.stderr
    pitch = card['scenarios']['pitch']
    assert not card['passed'] and not pitch['passed']
    problems = ' '.join(pitch['problems'])
    assert 'NaN or infinite current' in problems
    assert 'commands rejected by the plant' in problems and 'fail-safe events' in problems
    # Rejected from 0.3 s on: the plant timed out on the last 700 of its 1000 steps.
    assert pitch['values']['deadline_misses'] >= 650


@pytest.mark.timed
def test_a_controller_left_in_fail_safe_has_its_scenario_ended_early(tmp_path):
    result, card = bench(223, tmp_path, '--controller', f'{sys.executable} {ACME} --nan-after 0.2',
                         suite=FAIL_SAFE_SUITE)
    assert result.returncode == 1, result.stdout + result.stderr
    pitch = card['scenarios']['pitch']
    problems = pitch['problems']
    assert problems[0].startswith('in fail-safe for more than max_fail_safe_s (2 s) without a '
                                  'valid command (fail-safe '), problems
    assert [p for p in problems if p.startswith('1 fail-safe events (engaged from step 20')]
    # A step a second in fail-safe: ended a few steps after 0.2 s, not at wall_limit_s (150 s).
    assert 0.2 < pitch['cut_short_at_s'] < 0.25 and pitch['duration_s'] == 1.0
    assert pitch['wall_time_s'] < 60.0
    # Its figures are of a fifth of the road: none is compared with passive's.
    assert pitch['ratio_to_passive'] == {} and 'cg_acceleration_rms_m_per_s2' in pitch['values']
    assert f'| pitch | FAIL | cut short at {pitch["cut_short_at_s"]:.3f} of 1 s |' in \
        (tmp_path / 'out' / 'scorecard.md').read_text()


@pytest.mark.timed
def test_a_stalled_controller_is_stopped_and_failed(tmp_path):
    result, card = bench(25, tmp_path, '--controller',
                         f'{sys.executable} {ACME} --stall-after 0.3', suite=STALL_SUITE)
    assert result.returncode == 1, result.stdout + result.stderr
    pitch = card['scenarios']['pitch']
    assert 'not finished within wall_limit_s (10 s)' in ' '.join(pitch['problems'])
    assert pitch['wall_time_s'] < 10.0 + 30.0
    assert 'controller did not stop' in result.stderr   # it ignores SIGINT: killed


def test_an_unknown_suite_is_an_error_naming_it(tmp_path):
    result = subprocess.run([sys.executable, '-m', 'sus.cli.main', 'bench', '--law', 'passive',
                             '--suite', 'nonesuch'], capture_output=True, text=True)
    assert result.returncode == 2
    assert 'nonesuch.yaml: cannot read suite' in result.stderr


@pytest.mark.parametrize('program, why', [
    ('nonesuch', 'no such program'), ('ctrl.py', 'not an executable program'),
    ('sus_bench_no_such_controller', 'no such program')])
def test_a_controller_that_cannot_be_run_is_one_line_naming_it(tmp_path, program, why):
    (tmp_path / 'ctrl.py').write_text('print("not executable")\n')
    program = program if program.startswith('sus_') else str(tmp_path / program)
    result, card = bench(224, tmp_path, '--controller', f'{program} --fast')
    assert result.returncode == 2 and card is None
    assert result.stderr == f'sus bench: error: --controller: {program}: {why}\n'
    assert not (tmp_path / 'out').exists()   # refused before any run started


# The OUT folder -------------------------------------------------------------------------

def earlier_bench(out):
    """``out`` as an earlier sus bench left it: mark, scorecard, plots, bags and logs."""
    from sus.bench.folder import MARKER, MARKER_TEXT

    (out / 'bags' / 'pitch').mkdir(parents=True)
    (out / 'bags' / 'pitch' / 'metadata.yaml').write_text('rosbag2_bagfile_information: {}\n')
    (out / 'bags' / 'pitch' / 'pitch_0.mcap').write_bytes(b'mcap')
    (out / 'bags' / 'pitch' / 'pitch_0.mcap.damaged').write_bytes(b'mcap')
    (out / 'bags' / 'pitch.recorder.log').write_text('recording\n')
    (out / 'bags' / 'pitch.controller.log').write_text('commanding\n')
    (out / 'budget' / 'cpu_share_0.5').mkdir(parents=True)
    (out / MARKER).write_text(MARKER_TEXT)
    (out / 'scorecard.json').write_text(json.dumps(
        {'suite': 'quick', 'controller': 'passive', 'passed': True, 'scenarios': {}}))
    (out / 'scorecard.md').write_text('# Bench: passive\n')
    for name in ('ratios.png', 'budget.png', 'bump_time.png', 'bump_psd.png', 'bump_wk.png'):
        (out / name).write_bytes(b'png')


def mine(out, name, text='mine\n'):
    (out / name).parent.mkdir(parents=True, exist_ok=True)
    (out / name).write_text(text)


REFUSED = 'give a new or empty folder, or one of an earlier sus bench (which it replaces ' \
          'as a whole)'


@pytest.mark.parametrize('make, problem', [
    (lambda out: mine(out, 'scorecard.md'),
     'holds scorecard.md but no .sus-bench or scorecard.json of sus bench'),
    (lambda out: mine(out, 'bags/pitch/notes.txt'),
     'holds bags/pitch/notes.txt, which sus bench does not write'),
    (lambda out: mine(out, 'bags/pitch/pitch_0.mcap'),
     'holds bags but no .sus-bench or scorecard.json of sus bench'),
    (lambda out: mine(out, 'scorecard.json', '{"rows": []}'),
     'its scorecard.json is not one of sus bench'),
    (lambda out: mine(out, '.sus-bench'), 'its .sus-bench is not one of sus bench'),
    (lambda out: (earlier_bench(out), mine(out, 'notes.txt')),
     'holds notes.txt, which sus bench does not write'),
    # Replacing removes bags/ and budget/ whole: a user's file in them went with them.
    (lambda out: (earlier_bench(out), mine(out, 'bags/notes.txt')),
     'holds bags/notes.txt, which sus bench does not write'),
    (lambda out: (earlier_bench(out), mine(out, 'bags/pitch/mine.txt')),
     'holds bags/pitch/mine.txt, which sus bench does not write'),
    (lambda out: (earlier_bench(out), mine(out, 'bags/mybag/orig_0.mcap')),
     'holds bags/mybag/orig_0.mcap, which sus bench does not write'),
    (lambda out: (earlier_bench(out), mine(out, 'budget/cpu_share_0.5/x/y.txt')),
     'holds budget/cpu_share_0.5/x, which sus bench does not write'),
])
def test_an_out_holding_other_files_is_refused_before_any_node_starts(tmp_path, capsys, make,
                                                                      problem):
    from sus.cli.main import main

    out = tmp_path / 'out'
    out.mkdir()
    make(out)
    before = {path: path.read_bytes() for path in out.rglob('*') if path.is_file()}
    assert main(['bench', '--law', 'passive', '--suite', 'quick', '--out', str(out),
                 '--domain-id', '228', '--no-budget', '--quiet']) == 2
    captured = capsys.readouterr()
    assert captured.err == f'sus bench: error: --out: {out}: {problem}: {REFUSED}\n'
    assert captured.out == ''
    # Untouched, and nothing of the bench in it: no node started.
    assert {path: path.read_bytes() for path in out.rglob('*') if path.is_file()} == before


def test_an_out_that_is_a_file_is_refused(tmp_path):
    from sus.bench.folder import check_out

    (tmp_path / 'out').write_text('mine\n')
    with pytest.raises(ConfigError, match=f'^--out: {tmp_path / "out"}: is not a folder$'):
        check_out(tmp_path / 'out')


@pytest.mark.parametrize('marked', [True, False])   # False: a bench's of before the mark
def test_an_earlier_bench_is_replaced_as_a_whole(tmp_path, marked):
    from sus.bench.folder import MARKER, MARKER_TEXT, check_out, replace_out

    out = tmp_path / 'out'
    earlier_bench(out)
    if not marked:
        (out / MARKER).unlink()
    # A link it holds is removed, never what it links to.
    (tmp_path / 'elsewhere').mkdir()
    (tmp_path / 'elsewhere' / 'keep.txt').write_text('mine\n')
    (out / 'budget' / 'cpu_share_0.5').rmdir()
    (out / 'budget').rmdir()
    (out / 'budget').symlink_to(tmp_path / 'elsewhere')
    check_out(out)
    replace_out(out)
    assert [path.name for path in out.iterdir()] == [MARKER]
    assert (out / MARKER).read_text() == MARKER_TEXT
    assert (tmp_path / 'elsewhere' / 'keep.txt').read_text() == 'mine\n'
    check_out(out)   # and this bench's, stopped before its scorecard, is the next one's


def test_a_new_or_empty_out_is_written(tmp_path):
    from sus.bench.folder import MARKER, check_out, replace_out

    (tmp_path / 'empty').mkdir()
    for out in (tmp_path / 'empty', tmp_path / 'new' / 'out'):
        check_out(out)
        replace_out(out)
        assert [path.name for path in out.iterdir()] == [MARKER]


@pytest.mark.timed
def test_a_bench_run_again_into_its_out_scores_its_own_bags(tmp_path):
    from sus.bag.reader import Bag

    first, card = bench(228, tmp_path, '--law', 'passive')
    assert first.returncode == 0, first.stdout + first.stderr
    bag = Path(card['scenarios']['pitch']['bag'])
    first_run = Bag(bag).custom['run_id']
    (tmp_path / 'out' / 'gone_time.png').write_bytes(b'png')   # a scenario of another suite
    again, card = bench(228, tmp_path, '--law', 'passive')
    assert again.returncode == 0 and card['passed'], again.stdout + again.stderr
    pitch = card['scenarios']['pitch']
    assert pitch['problems'] == [] and pitch['bag'] == str(bag)
    assert pitch['ratio_to_passive']['cg_acceleration_rms_m_per_s2'] == pytest.approx(1.0,
                                                                                     abs=1e-9)
    assert Bag(bag).custom['run_id'] not in ('', first_run)
    assert not (tmp_path / 'out' / 'gone_time.png').exists()
    assert 'exists already' not in (tmp_path / 'out' / 'bags' / 'pitch.recorder.log').read_text()


# Compute budget -------------------------------------------------------------------------

def test_a_cpu_share_limits_the_processes_it_starts():
    from sus.bench.cpu import CpuLimitUnavailable, CpuShare

    try:
        share = CpuShare(0.2, f'sus-bench-test-{os.getpid()}')
    except CpuLimitUnavailable as error:
        pytest.skip(str(error))
    spin = ('import time\nend = time.monotonic() + 1.5\n'
            'while time.monotonic() < end:\n    pass\nprint(time.process_time())')
    try:
        result = subprocess.run(share.wrap([sys.executable, '-c', spin]), capture_output=True,
                                text=True, timeout=30)
    finally:
        share.remove()
    assert result.returncode == 0, result.stderr
    # Unlimited, the loop would take about 1.5 s of CPU; the share allows 0.2 of the wall
    # time (start-up included), with a margin for the quota's granularity.
    assert float(result.stdout) < 0.2 * 2.5 + 0.1


@pytest.mark.timed
def test_the_budget_sweep_runs_in_real_time_and_shows_a_late_controller(tmp_path):
    suite = SUITE + ('budget:\n  scenario: pitch\n  cpu_shares: [0.5]\n'
                     '  compute_delays_s: [0.002]\n')
    result, card = bench(26, tmp_path, '--law', 'passive', suite=suite)
    assert card is not None, result.stdout + result.stderr
    points = {point['limit']: point for point in card['budget']}
    assert set(points) <= {'cpu_share', 'compute_delay_s'} and 'compute_delay_s' in points
    # Answers 2 ms after each state, with a 1 ms step: hardly any command is in time.
    assert points['compute_delay_s']['commands_in_time_percent'] < 5.0
    assert (tmp_path / 'out' / 'budget.png').stat().st_size > 0
    assert '## Compute budget' in (tmp_path / 'out' / 'scorecard.md').read_text()
