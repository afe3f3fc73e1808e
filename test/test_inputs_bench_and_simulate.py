"""What a suite file or ``sus simulate``'s command line may hold: anything else is one line
naming the file (or the option) and the key, exit status 2, before anything runs."""

import json

import pytest
import yaml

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
     r'1e\+12 s; an offline run holds at most 3600 s at plant.rate_hz 1000 Hz \(3600000 steps, '
     r'every step in memory\)$'),
    # One step more than passive's offline reference holds at config/vehicle.yaml's 1 kHz.
    ('scenarios:\n  pitch: {road: pitch_mode, duration_s: 3600.001}\n',
     'scenarios.pitch.duration_s', r'3600.001 s; an offline run holds at most 3600 s'),
    ('scenarios:\n  pitch: {road: pitch_mode, duration_s: .inf}\n', 'scenarios.pitch.duration_s',
     r'inf s; an offline run holds at most 3600 s'),
    ('scenarios:\n  pitch: {road: pitch_mode, duration_s: -1.0}\n', 'scenarios.pitch.duration_s',
     r'must be a number > 0, got -1.0'),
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


def test_a_scenario_of_the_most_steps_an_offline_run_holds_passes(tmp_path):
    path = tmp_path / 'hour.yaml'
    path.write_text('scenarios:\n  pitch: {road: pitch_mode, duration_s: 3600.0}\n')
    assert load_suite(path).scenarios[0].duration_s == 3600.0


def test_the_run_length_bound_counts_steps_not_seconds():
    from sus.simulation import MAX_STEPS, too_long

    assert MAX_STEPS == 3_600_000   # an hour at 1 kHz, 3.5 GB of outputs
    assert too_long(3600.0, 1e-3) == ''
    assert too_long(14400.0, 1 / 250.0) == ''   # plant.rate_hz's lowest: 4 h
    assert too_long(36.0, 1e-5) == ''
    assert too_long(36.001, 1e-5) == ('36.001 s; an offline run holds at most 36 s at '
                                      'plant.rate_hz 100000 Hz (3600000 steps, every step in '
                                      'memory)')
    assert too_long(3600.0, 1e-5) != ''
    assert too_long(float('nan'), 1e-3) != ''


def test_a_simulation_is_never_longer_than_the_bound():
    from sus.simulation import n_steps

    assert n_steps(36.0, 1e-5) == 3_600_000
    with pytest.raises(ValueError, match=r'^duration_s: 3600 s; an offline run holds at most '
                                         r'36 s at plant.rate_hz 100000 Hz'):
        n_steps(3600.0, 1e-5)


FAST_PLANT = '/**:\n  ros__parameters:\n    plant:\n      rate_hz: 1.0e5\n'


@pytest.mark.parametrize('duration, line', [
    # 360 million steps: 350 GB, where 3600 s at 1 kHz passes.
    ('3600', '--duration: 3600 s; an offline run holds at most 36 s at plant.rate_hz 100000 '
             'Hz (3600000 steps, every step in memory)'),
    ('36.001', '--duration: 36.001 s; an offline run holds at most 36 s at plant.rate_hz '
               '100000 Hz'),
    ('1e12', '--duration: 1e+12 s; an offline run holds at most 36 s'),
])
def test_a_simulation_of_too_many_steps_is_one_line_before_the_run(tmp_path, capsys, duration,
                                                                    line):
    from sus.config import default_files

    fast = tmp_path / 'fast.yaml'
    fast.write_text(FAST_PLANT)
    vehicle = ['--vehicle', str(default_files('vehicle')[0]), '--vehicle', str(fast)]
    assert main([*SIMULATE, '--duration', duration, *vehicle]) == 2
    out, err = capsys.readouterr()
    assert out == ''
    assert err.startswith(f'sus simulate: error: {line}') and err.count('\n') == 1, err


@pytest.mark.parametrize('changes, key, seconds, rate', [
    # An axis of the plant's rate: the run of 3600 s at 100 kHz is the one named.
    ({'duration_s': 3600.0, 'axes': {'plant.rate_hz': [1000.0, 1.0e5]}}, 'duration_s', '3600',
     '100000'),
    ({'duration_s': 40.0, 'params_files': ['fast.yaml']}, 'duration_s', '40', '100000'),
    ({'kind': 'ride_limited_speed', 'road_classes': ['C'], 'distance_m': 400.0,
      'speeds_m_per_s': [1.0, 20.0], 'params_files': ['fast.yaml']}, 'distance_m', '400',
     '100000'),
])
def test_a_study_of_runs_of_too_many_steps_is_refused(tmp_path, changes, key, seconds, rate):
    from sus.cli.sweep import _check_run_length
    from sus.study.spec import load_study

    (tmp_path / 'fast.yaml').write_text(FAST_PLANT)
    document = {'laws': ['passive'], 'roads': ['iso8608'], 'start_s': 0.2, **changes}
    if 'kind' in changes:
        del document['roads']
    path = tmp_path / 'study.yaml'
    path.write_text(yaml.safe_dump(document))
    with pytest.raises(ConfigError, match=rf'^{path}: {key}: runs of {seconds} s; an offline '
                                          rf'run holds at most 36 s at plant.rate_hz {rate} Hz'):
        _check_run_length(load_study(str(path)))


def test_a_study_of_runs_within_the_bound_passes(tmp_path):
    from sus.cli.sweep import _check_run_length
    from sus.study.spec import load_study

    path = tmp_path / 'study.yaml'
    path.write_text(yaml.safe_dump({'laws': ['passive'], 'roads': ['iso8608'],
                                    'duration_s': 3600.0, 'start_s': 0.2,
                                    'axes': {'plant.rate_hz': [250.0, 1000.0]}}))
    _check_run_length(load_study(str(path)))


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
    # Refused by the road itself, the roads file was named beside --set.
    (['--set', 'wavenumber_min=abc'],
     "(--set): iso8608: wavenumber_min must be a finite number > 0, got 'abc'\n"),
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


def skyhook_gain_file(tmp_path, gain, name='ctrl.yaml'):
    path = tmp_path / name
    path.write_text('/**:\n  ros__parameters:\n    continuous_skyhook:\n'
                    f'      skyhook_gain_N_s_per_m: {gain}\n')
    return path


SKYHOOK = ['simulate', '--road', 'step', '--controller', 'continuous_skyhook', '--duration',
           '0.5', '--json']


@pytest.mark.parametrize('gain', ['-5.0', '1000.0'])
def test_a_law_s_section_in_a_vehicle_file_is_refused_before_the_run(tmp_path, capsys, gain):
    # It was ignored: the default gain ran, exit status 0.
    from sus.config import default_files

    path = skyhook_gain_file(tmp_path, gain)
    vehicle = ['--vehicle', str(default_files('vehicle')[0]), '--vehicle', str(path)]
    assert main([*SKYHOOK, *vehicle]) == 2
    out, err = capsys.readouterr()
    assert out == ''
    assert err == (f'sus simulate: error: {path}: continuous_skyhook.skyhook_gain_N_s_per_m: a '
                   f'parameter of config/controllers.yaml, not of a --vehicle file: a law\'s '
                   f'gains go in --controllers\n')


def test_a_vehicle_section_in_a_controllers_file_is_refused(tmp_path, capsys):
    from sus.config import default_files

    path = tmp_path / 'heavy.yaml'
    path.write_text('/**:\n  ros__parameters:\n    vehicle:\n      sprung_mass_kg: 3.0e4\n')
    controllers = ['--controllers', str(default_files('controllers')[0]), '--controllers',
                   str(path)]
    assert main([*SKYHOOK, *controllers]) == 2
    assert capsys.readouterr().err == (
        f'sus simulate: error: {path}: vehicle.sprung_mass_kg: a parameter of '
        f'config/vehicle.yaml, not of a --controllers file: the vehicle\'s go in --vehicle\n')


def test_a_law_s_gains_given_with_controllers_are_run_and_checked(tmp_path, capsys):
    from sus.config import default_files

    assert main(SKYHOOK) == 0
    default = json.loads(capsys.readouterr().out)['cg_acceleration_rms_m_per_s2']
    controllers = ['--controllers', str(default_files('controllers')[0]), '--controllers']
    assert main([*SKYHOOK, *controllers, str(skyhook_gain_file(tmp_path, '1000.0'))]) == 0
    low_gain = json.loads(capsys.readouterr().out)['cg_acceleration_rms_m_per_s2']
    # 1 kN s/m of skyhook instead of 44: less comfort on the step.
    assert (default, low_gain) == (pytest.approx(0.826, rel=0.01),
                                   pytest.approx(1.073, rel=0.01))
    bad = skyhook_gain_file(tmp_path, '-5.0', 'bad.yaml')
    assert main([*SKYHOOK, *controllers, str(bad)]) == 2
    assert capsys.readouterr().err.startswith(
        f'sus simulate: error: {bad}: continuous_skyhook: skyhook_gain_N_s_per_m must be in')


def test_a_road_parameter_set_twice_is_refused(capsys):
    # The last won without a word.
    assert main(['simulate', '--road', 'step', '--controller', 'passive', '--set',
                 'height_m=0.1', '--set', 'height_m=0.2']) == 2
    assert capsys.readouterr().err == ('sus simulate: error: --set: height_m: given twice (0.1, '
                                       'then 0.2)\n')


@pytest.mark.parametrize('text, line', [
    # An integer for a double: the plant refuses it as it starts.
    ('/**:\n  ros__parameters:\n    vehicle:\n      sprung_mass_kg: 25000\n',
     'vehicle.sprung_mass_kg: expected a double, got the integer 25000: the nodes refuse an '
     'integer for a double, write 25000.0'),
    ('/plant:\n  ros__parameters:\n    nosuchkey: 1\n',
     '/plant: nosuchkey: unknown parameter of the plant node'),
    ('/nosuchnode:\n  ros__parameters:\n    mode: lockstep\n',
     '/nosuchnode: no sus node is named nosuchnode (known: plant, controller, road, or a '
     'wildcard: * or **)'),
])
def test_a_vehicle_file_the_nodes_would_refuse_is_one_line(tmp_path, capsys, text, line):
    from sus.config import default_files

    path = tmp_path / 'mine.yaml'
    path.write_text(text)
    assert main([*SIMULATE, '--vehicle', str(default_files('vehicle')[0]), '--vehicle',
                 str(path)]) == 2
    assert capsys.readouterr().err == f'sus simulate: error: {path}: {line}\n'


def test_a_figure_that_is_no_number_is_null_in_the_json(capsys):
    # A road with no motion has no crest factor: it was printed as NaN, which JSON has not
    # (jq and strict parsers refused the whole output).
    assert main(['simulate', '--road', 'flat', '--controller', 'passive', '--duration', '0.2',
                 '--json']) == 0

    def refuse(constant):
        raise ValueError(f'{constant} is not JSON')

    metrics = json.loads(capsys.readouterr().out, parse_constant=refuse)
    assert metrics['crest_factor'] is None
    assert metrics['cg_acceleration_rms_m_per_s2'] == 0.0
