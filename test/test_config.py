import pytest

from sus.config import ConfigError, load_law, load_model, load_params_file, load_road


def write(tmp_path, text, name='params.yaml'):
    path = tmp_path / name
    path.write_text(text)
    return path


def test_defaults_load(model_and_options):
    model, options = model_and_options
    assert model.vehicle.sprung_mass_kg == 22000.0
    assert options == {'step_s': 0.001, 'substeps': 2}


def test_nested_sections_become_dotted_names(tmp_path):
    path = write(tmp_path, '/**:\n  ros__parameters:\n    a:\n      b: 1\n'
                           'plant:\n  ros__parameters:\n    a:\n      b: 2\n')
    assert load_params_file(path) == {'a.b': 1}
    assert load_params_file(path, 'plant') == {'a.b': 2}


def test_override_file_changes_one_value(tmp_path):
    path = write(tmp_path,
                 '/**:\n  ros__parameters:\n    vehicle:\n      sprung_mass_kg: 20000.0\n')
    from sus.config import default_files
    model, _ = load_model(default_files('vehicle') + [path])
    assert model.vehicle.sprung_mass_kg == 20000.0
    assert model.vehicle.unsprung_mass_kg == 200.0


HEAD = '/**:\n  ros__parameters:\n'


@pytest.mark.parametrize('text, message', [
    (HEAD + '    vehicle:\n      sprung_mass_kg: -5.0\n',
     r'override.yaml: vehicle: sprung_mass_kg must be in \[0, inf\], got -5.0'),
    (HEAD + '    vehicle:\n      sprung_mass_kg: heavy\n',
     'vehicle: sprung_mass_kg must be a number'),
    (HEAD + '    damper:\n      model: magic\n', 'damper: model must be one of bingham, bouc_wen'),
    (HEAD + '    damper:\n      model: bouc_wen\n      coil_time_constant_s: 0.0\n',
     'override.yaml.*damper: damper.coil_time_constant_s must be finite and > 0'),
    (HEAD + '    damper:\n      model: bouc_wen\n      alpha_max_N_per_m: 1.0\n',
     'damper: damper.alpha_max_N_per_m must be at least alpha_min_N_per_m'),
    (HEAD + '    plant:\n      rate_hz: 0\n', r'plant: rate_hz must be in \[250, 100000\], got 0'),
    (HEAD + '    plant:\n      clock_period_steps: 0\n',
     r'plant: clock_period_steps must be in \[1, 50\], got 0'),
    (HEAD + '    vehicle:\n      tyre_rate: 1.0\n', 'unknown parameter.*tyre_rate'),
    (HEAD + '    vehicle:\n      suspension_travel_limit_m: 0.0\n',
     'override.yaml.*vehicle: suspension_travel_limit_m must be finite and > 0'),
    (HEAD + '    damper:\n      damping_max_N_s_per_m: .inf\n',
     'override.yaml: damper: damping_max_N_s_per_m must be in'),
    (HEAD + '    plant:\n      rate_hz: 3.0\n', r'override.yaml: plant: rate_hz must be in \[250'),
    (HEAD + '    vehicel:\n      sprung_mass_kg: 1.0\n',
     'override.yaml: vehicel.sprung_mass_kg: unknown section'),
    (HEAD + '    sprung_mass_kg: 1.0\n', 'override.yaml: sprung_mass_kg: unknown section'),
    # The CG ahead of every axle: the rear wheels would hang from the body.
    (HEAD + '    vehicle:\n      axle_positions_m: [10.0, 9.5, 9.0, 8.5]\n',
     r'override.yaml.*vehicle: axle_positions_m \[10.0, 9.5, 9.0, 8.5\] leave a wheel without '
     r'load at rest \(lowest static corner load -5.698e\+05 N\)'),
    (HEAD + '    vehicle:\n      axle_positions_m: [1.0, 1.0, 1.0, 1.0]\n',
     r'vehicle: axle_positions_m \[1.0, 1.0, 1.0, 1.0\] leave a wheel without load at rest'),
])
def test_bad_values_name_key_and_file(tmp_path, text, message):
    from sus.config import default_files
    path = write(tmp_path, text, 'override.yaml')
    with pytest.raises(ConfigError, match=message):
        load_model(default_files('vehicle') + [path])


def test_damper_model_selects_bouc_wen(bouc_wen_model_and_options):
    model, options = bouc_wen_model_and_options
    assert type(model.damper).__name__ == 'BoucWenDamper'
    assert model.damper.coil_time_constant_s == 0.015
    assert options['substeps'] == 8
    # The controllers' map: the Bingham damper of the same keys as the default model.
    assert model.damper.nominal == load_model()[0].damper


def test_missing_key_is_named(tmp_path):
    path = write(tmp_path, '/**:\n  ros__parameters:\n    vehicle:\n      sprung_mass_kg: 1.0\n'
                           '    damper:\n      model: bingham\n')
    expected = 'only.yaml: vehicle: missing parameter.*axle_positions_m'
    with pytest.raises(ConfigError, match=expected):
        load_model([write(tmp_path, path.read_text(), 'only.yaml')])


@pytest.mark.parametrize('text, message', [
    ('a: [1, 2\n', 'not valid YAML'),
    ('- 1\n- 2\n', 'expected a mapping of node names'),
    ('/**:\n  params: {}\n', 'expected a ros__parameters mapping'),
])
def test_malformed_files(tmp_path, text, message):
    with pytest.raises(ConfigError, match=message):
        load_params_file(write(tmp_path, text))


@pytest.mark.parametrize('text, message', [
    # rcl refuses these too; the offline tools used to leave the defaults.
    ('vehicle:\n  sprung_mass_kg: 20000.0\n',
     '^[^\n]*params.yaml: vehicle: expected a ros__parameters mapping$'),
    ('base: &b\n  sprung_mass_kg: 20000.0\n' + HEAD + '    vehicle:\n      <<: *b\n',
     r'params.yaml: not valid YAML: an alias \(\*b\): ROS 2 reads no aliases'),
    # Valid ROS, read by a node of that name only: the offline tools and the other nodes
    # would run another vehicle than the plant.
    ('/plant:\n  ros__parameters:\n    vehicle:\n      sprung_mass_kg: 20000.0\n',
     r'^[^\n]*params.yaml: /plant: vehicle: a model section goes under /\*\* \(every node '
     r'and the offline tools read it there\)$'),
    ('plant:\n  ros__parameters:\n    damper:\n      current_max_A: 1.0\n',
     r'params.yaml: plant: damper: a model section goes under /\*\*'),
    # One parameter spelt nested and dotted: the last won, so the order decided.
    (HEAD + '    vehicle:\n      sprung_mass_kg: 22000.0\n    vehicle.sprung_mass_kg: 1000.0\n',
     r'params.yaml: vehicle.sprung_mass_kg: given twice \(nested and dotted\)'),
    # Spelt dotted, the same section under a node's name: the plant read 1000 kg, the
    # offline tools 22000.
    ('plant:\n  ros__parameters:\n    vehicle.sprung_mass_kg: 1000.0\n',
     r'params.yaml: plant: vehicle.sprung_mass_kg: a model section goes under /\*\*'),
    (HEAD + '    vehicle: 5\n', '^[^\n]*params.yaml: vehicle: expected a mapping of its '
                               'parameters, got 5$'),
])
def test_what_the_offline_tools_would_not_read_is_refused(tmp_path, text, message):
    from sus.config import default_files
    with pytest.raises(ConfigError, match=message):
        load_model(default_files('vehicle') + [write(tmp_path, text)])


def test_the_nodes_own_parameters_under_their_names_pass_offline(tmp_path):
    from sus.config import config_dir, default_files
    path = write(tmp_path, 'plant:\n  ros__parameters:\n    mode: lockstep\n'
                           '    use_sim_time: true\n' + HEAD
                 + '    vehicle:\n      sprung_mass_kg: 20000.0\n')
    model, _ = load_model(default_files('vehicle') + [path, config_dir() / 'nodes.yaml'])
    assert model.vehicle.sprung_mass_kg == 20000.0


def test_missing_file(tmp_path):
    with pytest.raises(ConfigError, match='nowhere.yaml: cannot read'):
        load_params_file(tmp_path / 'nowhere.yaml')


def test_unknown_law_and_road(model):
    with pytest.raises(ConfigError, match="unknown law 'mpc'"):
        load_law('mpc', model.damper)
    with pytest.raises(ConfigError, match='road profile must be one of'):
        load_road('cobbles', model.vehicle.axle_positions_m)


def test_road_override_from_command_line(model):
    road = load_road('step', model.vehicle.axle_positions_m, overrides={'height_m': 0.2})
    assert road.heights(0.0)[0] == 0.2


@pytest.mark.parametrize('text, message', [
    (HEAD + '    sensors:\n      deflection_sensor:\n        delay_s: 0.0015\n',
     'override.yaml.*sensors: deflection_sensor.delay_s must be a whole number of plant steps'),
    (HEAD + '    sensors:\n      seed: 1.5\n', 'sensors: seed must be an integer >= 0'),
    (HEAD + '    estimator:\n      derivative_time_constant_s: 0.0\n',
     'override.yaml.*estimator: derivative_time_constant_s must be finite and > 0'),
])
def test_bad_sensor_values_name_key_and_file(tmp_path, text, message):
    from sus.config import default_files, load_estimator, load_sensors
    files = default_files('sensors') + [write(tmp_path, text, 'override.yaml')]
    with pytest.raises(ConfigError, match=message):
        load_sensors(1000.0, files)
        load_estimator(0.001, files)


def test_a_binary_params_file_is_one_error(tmp_path):
    path = tmp_path / 'binary.yaml'
    path.write_bytes(b'\x00\xab\xff' * 40)
    with pytest.raises(ConfigError, match='binary.yaml: not a text file'):
        load_model([path])
