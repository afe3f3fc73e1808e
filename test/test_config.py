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
     r'override.yaml: vehicle: sprung_mass_kg must be a finite number in \[0, inf\], got -5.0'),
    (HEAD + '    vehicle:\n      sprung_mass_kg: heavy\n',
     "override.yaml: vehicle.sprung_mass_kg: expected a double, got the string 'heavy'$"),
    (HEAD + '    damper:\n      model: magic\n', 'damper: model must be one of bingham, bouc_wen'),
    (HEAD + '    damper:\n      model: bouc_wen\n      coil_time_constant_s: 0.0\n',
     'override.yaml.*damper: damper.coil_time_constant_s must be finite and > 0'),
    (HEAD + '    damper:\n      model: bouc_wen\n      alpha_max_N_per_m: 1.0\n',
     'damper: damper.alpha_max_N_per_m must be at least alpha_min_N_per_m'),
    (HEAD + '    plant:\n      rate_hz: 0.0\n',
     r'plant: rate_hz must be in \[250, 100000\], got 0.0'),
    (HEAD + '    plant:\n      clock_period_steps: 0\n',
     r'plant: clock_period_steps must be in \[1, 50\], got 0'),
    (HEAD + '    vehicle:\n      tyre_rate: 1.0\n', 'unknown parameter.*tyre_rate'),
    (HEAD + '    vehicle:\n      suspension_travel_limit_m: 0.0\n',
     'override.yaml.*vehicle: suspension_travel_limit_m must be finite and > 0'),
    (HEAD + '    damper:\n      damping_max_N_s_per_m: .inf\n',
     'override.yaml: damper: damping_max_N_s_per_m must be in'),
    (HEAD + '    plant:\n      rate_hz: 3.0\n', r'override.yaml: plant: rate_hz must be in \[250'),
    # The nodes refused it, the offline tools ran it.
    (HEAD + '    plant:\n      rate_hz: 70001.0\n',
     'override.yaml: plant: rate_hz 70001.0 does not give a whole number of nanoseconds'),
    (HEAD + '    vehicel:\n      sprung_mass_kg: 1.0\n',
     'override.yaml: vehicel.sprung_mass_kg: unknown section'),
    (HEAD + '    sprung_mass_kg: 1.0\n', 'override.yaml: sprung_mass_kg: unknown section'),
    # The CG ahead of every axle: the rear wheels would hang from the body.
    (HEAD + '    vehicle:\n      axle_positions_m: [10.0, 9.5, 9.0, 8.5]\n',
     r'override.yaml.*vehicle: axle_positions_m \[10.0, 9.5, 9.0, 8.5\] leave a wheel without '
     r'load at rest \(lowest static corner load -5.698e\+05 N\)'),
    # Two axles in one place would be two wheels on one spot of the road.
    (HEAD + '    vehicle:\n      axle_positions_m: [2.388, 2.388, -1.312, -2.812]\n',
     r'vehicle: axle_positions_m must run from front \(largest\) to rear, each behind the one '
     r'before, got \[2.388, 2.388, -1.312, -2.812\]'),
    (HEAD + '    vehicle:\n      sprung_mass_kg: 1.0e308\n',
     r'vehicle: the static corner loads are not finite numbers \(.*\): a mass or a length too '
     r'large'),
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
    (HEAD + '    sensors:\n      seed: 1.5\n',
     'override.yaml: sensors.seed: expected an integer, got the double 1.5$'),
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


@pytest.mark.parametrize('text, line', [
    # rclpy refuses a parameter of another type than it is declared with: "Trying to set
    # parameter 'vehicle.sprung_mass_kg' to '25000' of type 'INTEGER', expecting type
    # 'DOUBLE'" (rclpy.node.Node.declare_parameters); the offline tools read it as 25000 kg.
    (HEAD + '    vehicle:\n      sprung_mass_kg: 25000\n',
     'vehicle.sprung_mass_kg: expected a double, got the integer 25000: the nodes refuse an '
     'integer for a double, write 25000.0'),
    (HEAD + '    vehicle:\n      sprung_mass_kg: 0x61A8\n',
     'vehicle.sprung_mass_kg: expected a double, got the integer 25000: the nodes refuse an '
     'integer for a double, write 25000.0'),
    (HEAD + '    vehicle:\n      sprung_mass_kg:\n',
     'vehicle.sprung_mass_kg: expected a double, got no value'),
    (HEAD + '    vehicle:\n      axle_positions_m: [3, 1, -1, -3]\n',
     'vehicle.axle_positions_m: expected a double array, got the integer array [3, 1, -1, -3]: '
     'the nodes refuse integers for doubles, write each with a dot'),
    # rcl ends the node: "Sequence should be of same type".
    (HEAD + '    vehicle:\n      axle_positions_m: [3.0, 1, -1.0, -3.0]\n',
     'vehicle.axle_positions_m: expected a double array, got [3.0, 1, -1.0, -3.0], which ROS 2 '
     'takes for no parameter (an array holds one type)'),
    (HEAD + '    plant:\n      substeps: 2.0\n',
     'plant.substeps: expected an integer, got the double 2.0'),
    (HEAD + '    damper:\n      model: 1\n', 'damper.model: expected a string, got the integer 1'),
])
def test_a_value_the_nodes_refuse_for_its_type_is_refused(tmp_path, text, line):
    import re

    from sus.config import default_files
    path = write(tmp_path, text, 'typed.yaml')
    with pytest.raises(ConfigError, match=f'^{re.escape(f"{path}: {line}")}$'):
        load_model(default_files('vehicle') + [path])


def check_node_sections(path):
    """sus.config.check_node_sections with sus's nodes, as the offline verbs call it."""
    from sus.config import check_node_sections
    from sus.node_parameters import NODES
    from sus.nodes.parameters import ROS_PARAMETERS

    check_node_sections([path], NODES, ROS_PARAMETERS)


@pytest.mark.parametrize('text, line', [
    ('/plant:\n  ros__parameters:\n    nosuchkey: 1\n',
     '/plant: nosuchkey: unknown parameter of the plant node'),
    # The plant's, not the road's.
    ('road:\n  ros__parameters:\n    watchdog_timeout_steps: 3\n',
     'road: watchdog_timeout_steps: unknown parameter of the road node'),
    ("'/*':\n  ros__parameters:\n    nosuchkey: 1\n",
     '/\\*: nosuchkey: unknown parameter of every sus node'),
    ('/nosuchnode:\n  ros__parameters:\n    mode: lockstep\n',
     r'/nosuchnode: no sus node is named nosuchnode \(known: plant, controller, road, or a '
     r'wildcard: \* or \*\*\)'),
    ('/ns/recorder:\n  ros__parameters:\n    use_sim_time: true\n',
     '/ns/recorder: no sus node is named recorder'),
    # Of the type the node declares it with, as in a section of the model.
    ('plant:\n  ros__parameters:\n    publish_sensors: 1\n',
     'plant: publish_sensors: expected a bool, got the integer 1$'),
    ('/**/controller:\n  ros__parameters:\n    compute_delay_s: 0\n',
     r'/\*\*/controller: compute_delay_s: expected a double, got the integer 0: the nodes refuse '
     r'an integer for a double, write 0.0$'),
])
def test_a_node_section_holds_only_that_node_s_parameters(tmp_path, text, line):
    path = write(tmp_path, text, 'nodes.yaml')
    with pytest.raises(ConfigError, match=f'^{path}: {line}'):
        check_node_sections(path)


def test_the_parameters_of_each_node_under_any_name_rcl_gives_it_pass(tmp_path):
    from sus.config import config_dir
    path = write(tmp_path, "'/*':\n  ros__parameters:\n    realtime_priority: 10\n"
                           '/ns/**/controller:\n  ros__parameters:\n    law: passive\n'
                           '    use_sim_time: true\n    start_type_description_service: false\n'
                           'road:\n  ros__parameters:\n    lead_steps: 5\n' + HEAD
                 + '    vehicle:\n      sprung_mass_kg: 2.0e4\n')
    check_node_sections(path)
    check_node_sections(config_dir() / 'nodes.yaml')


@pytest.mark.parametrize('value', ['.nan', '.inf', '-.inf', '-5.0'])
def test_every_number_a_key_of_an_unbounded_range_refuses_is_one_message(tmp_path, value):
    # NaN was out of [0, inf], inf in it: "must be in [0, inf], got nan", but "must be finite
    # and > 0, got inf" (the core's words).
    from sus.config import default_files
    path = write(tmp_path, HEAD + f'    vehicle:\n      sprung_mass_kg: {value}\n')
    got = {'.nan': 'nan', '.inf': 'inf', '-.inf': '-inf', '-5.0': '-5.0'}[value]
    with pytest.raises(ConfigError, match=rf'^{path}: vehicle: sprung_mass_kg must be a finite '
                                          rf'number in \[0, inf\], got {got}$'):
        load_model(default_files('vehicle') + [path])


def test_a_section_no_file_holds_names_the_files_read(tmp_path, model):
    path = write(tmp_path, HEAD + '    continuous_skyhook:\n      skyhook_gain_N_s_per_m: 1.0e3\n'
                                  '      damping_min_N_s_per_m: 1500.0\n'
                                  '      damping_max_N_s_per_m: 44000.0\n', 'ctrl.yaml')
    assert load_law('continuous_skyhook', model.damper, [path]) is not None
    with pytest.raises(ConfigError, match=rf'^{path}: passive: missing parameter\(s\) for passive: '
                                          rf'damping_N_s_per_m$'):
        load_law('passive', model.damper, [path])


@pytest.mark.parametrize('text, problem', [
    ('base: &b\n  sprung_mass_kg: 20000.0\n' + HEAD + '    vehicle:\n      <<: *b\n',
     r'an alias \(\*b\): ROS 2 reads no aliases in a params file; write the values out '
     r'\(line 6, column 11\)'),
    (HEAD + '    vehicle:\n\t  sprung_mass_kg: 1.0\n',
     r"found character '\\t' that cannot start any token \(line 4, column 1\), while scanning "
     r'for the next token'),
    (HEAD + '    vehicle:\n      <<: {sprung_mass_kg: 1.0}\n',
     r'a merge key \(<<\): ROS 2 merges no mappings in a params file; write the values out '
     r'\(line 4, column 7\)'),
    (HEAD + '    a: [1.0, 2.0\n',
     r"expected ',' or '\]', but got '<stream end>' \(line 4, column 1\), while parsing a flow "
     r'sequence from line 3, column 8'),
    (HEAD + '    a: ' + '[' * 2000 + ']' * 2000 + '\n',
     r'nested more than 100 levels deep \(line 3, column 105\)'),
    (HEAD + '    a: !!int 1e3\n',
     r"tag:yaml.org,2002:int: invalid literal for int\(\) with base 10: '1e3' \(line 3, "
     r'column 8\)'),
])
def test_a_yaml_error_is_one_line_naming_file_and_line(tmp_path, text, problem):
    path = write(tmp_path, text)
    with pytest.raises(ConfigError, match=f'^{path}: not valid YAML: {problem}$'):
        load_params_file(path)
