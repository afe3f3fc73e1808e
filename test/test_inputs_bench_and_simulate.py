"""What a suite file or ``sus simulate``'s command line may hold: anything else is one line
naming the file (or the option) and the key, exit status 2, before anything runs."""

import pytest

from sus.bench.suite import load_suite
from sus.cli.main import main
from sus.config import ConfigError

SCENARIO = 'scenarios:\n  pitch: {road: pitch_mode, duration_s: 0.5}\n'


@pytest.mark.parametrize('text, key, problem', [
    ('thresholds: {cg_acceleration_rms_m_per_s2: {max_ratio: .nan}}\n' + SCENARIO,
     'thresholds.cg_acceleration_rms_m_per_s2.max_ratio', 'must be a finite number, got nan'),
    ('thresholds: {deadline_misses: {max: .inf}}\n' + SCENARIO,
     'thresholds.deadline_misses.max', 'must be a finite number, got inf'),
    ('thresholds: {cg_acceleration_rms_m_per_s2: {min: 2.0, max: 1.0}}\n' + SCENARIO,
     'thresholds.cg_acceleration_rms_m_per_s2', 'min 2 is above max 1: no value meets both'),
    # The scenario's bound against the suite's it is merged with.
    ('thresholds: {wk_rms_m_per_s2: {min_ratio: 0.5}}\nscenarios:\n  pitch: {road: pitch_mode, '
     'duration_s: 0.5, thresholds: {wk_rms_m_per_s2: {max_ratio: 0.25}}}\n',
     'scenarios.pitch.thresholds.wk_rms_m_per_s2',
     'min_ratio 0.5 is above max_ratio 0.25: no value meets both'),
    ('wall_limit_s: .inf\n' + SCENARIO, 'wall_limit_s', r'must be a number in \(0, 86400\]'),
    ('start_timeout_s: .nan\n' + SCENARIO, 'start_timeout_s', r'must be a number in \(0, 86400'),
    ('command_timeout_s: 1.0e4\n' + SCENARIO, 'command_timeout_s',
     r'must be a number in \(0, 3600\], got 10000.0'),
    ('scenarios:\n  pitch: {road: pitch_mode, duration_s: 1.0e12}\n', 'scenarios.pitch.duration_s',
     r'must be a number in \(0, 3600\]'),
    ('scenarios:\n  pitch: {road: pitch_mode, duration_s: 0.0005}\n',
     'scenarios.pitch.duration_s', r'must be at least one plant step \(0.001 s\), got 0.0005'),
    ('scenarios:\n  ../../../../tmp/x: {road: pitch_mode, duration_s: 0.5}\n',
     'scenarios.../../../../tmp/x', 'must be a plain name'),
    ('scenarios:\n  .hidden: {road: pitch_mode, duration_s: 0.5}\n', 'scenarios..hidden',
     'must be a plain name'),
    # Read as the number 1, it would share the folder of a scenario named '1'.
    ('scenarios:\n  1: {road: pitch_mode, duration_s: 0.5}\n', 'scenarios.1',
     'must be a plain name'),
])
def test_a_suite_value_that_cannot_be_run_or_judged_is_refused(tmp_path, text, key, problem):
    path = tmp_path / 'mine.yaml'
    path.write_text(text)
    with pytest.raises(ConfigError, match=f'^{path}: {key}: {problem}'):
        load_suite(path)


def test_a_scenario_is_no_longer_than_an_offline_run_may_be():
    from sus.bench.suite import MAX_DURATION_S
    from sus.cli.arguments import MAX_SIMULATED_S

    # passive's reference on the scenario's road runs offline, as sus simulate does.
    assert MAX_DURATION_S == MAX_SIMULATED_S


def test_a_scenario_given_twice_is_refused(tmp_path):
    path = tmp_path / 'mine.yaml'
    path.write_text(SCENARIO + '  pitch: {road: bump, duration_s: 0.5}\n')
    with pytest.raises(ConfigError, match=f"^{path}: not valid YAML: duplicate key 'pitch' on "
                                          "line 3$"):
        load_suite(path)


SIMULATE = ['simulate', '--road', 'iso8608', '--controller', 'passive', '--duration', '0.01']


@pytest.mark.parametrize('arguments, line', [
    (['--duration', '0.0005'],
     '--duration: 0.0005 s is shorter than one plant step (0.001 s)'),
    (['--duration', '1e-9'], '--duration: 1e-09 s is shorter than one plant step (0.001 s)'),
    (['--out', '/dev/null'], '--out: /dev/null: cannot make the folder: File exists'),
    (['--set', 'spede_m_per_s=15'],
     "(--set): iso8608: unknown parameter(s): spede_m_per_s (known: "),
    (['--set', 'speed_m_per_s=-3'],
     '(--set): iso8608: speed_m_per_s must be in [0, 50], got -3'),
])
def test_a_simulate_mistake_is_one_line_before_the_run(capsys, arguments, line):
    assert main(SIMULATE + arguments) == 2
    out, err = capsys.readouterr()
    assert out == ''
    assert err.startswith(f'sus simulate: error: {line}') and err.count('\n') == 1, err


def test_out_may_not_be_a_file(tmp_path, capsys):
    path = tmp_path / 'afile'
    path.write_text('')
    assert main(SIMULATE + ['--out', str(path)]) == 2
    assert capsys.readouterr().err == (f'sus simulate: error: --out: {path}: cannot make the '
                                       f'folder: File exists\n')
