"""A node's --params-file files are checked before ROS reads them: one line naming file and
key for a file that is missing, binary, empty, not a params file, or that names a parameter
no sus schema knows; a file of known parameters, for any node, passes."""

import os
import re

import pytest

from sus.config import ConfigError, config_dir
from sus.nodes.parameters import check_params_files

HEAD = '/**:\n  ros__parameters:\n'


def argv(path):
    return ['plant', '--ros-args', '-p', 'mode:=lockstep', '--params-file', str(path)]


@pytest.mark.parametrize('text, message', [
    ('', 'empty.yaml: expected a mapping'),
    ('just words\n', 'empty.yaml: expected a mapping'),
    ('{unclosed: [\n', 'empty.yaml: not valid YAML'),
    (HEAD + '    vehicle:\n      sprung_mas_kg: 1.0\n',
     'empty.yaml: vehicle.sprung_mas_kg: unknown parameter'),
    (HEAD + '    vehicel:\n      sprung_mass_kg: 1.0\n',
     'empty.yaml: vehicel.sprung_mass_kg: unknown parameter'),
    ('plant:\n  ros__parameters:\n    watchdog_timeout_step: 3\n',
     'empty.yaml: watchdog_timeout_step: unknown parameter'),
    # rcl would end the node with a traceback.
    ('vehicle:\n  sprung_mass_kg: 20000.0\n',
     'empty.yaml: vehicle: expected a ros__parameters mapping'),
    (HEAD + '    vehicle:\n      sprung_mass_kg: 1.0\n      sprung_mass_kg: 2.0\n',
     "empty.yaml: not valid YAML: duplicate key 'sprung_mass_kg' on line 5"),
])
def test_a_bad_params_file_is_one_error(tmp_path, text, message):
    path = tmp_path / 'empty.yaml'
    path.write_text(text)
    with pytest.raises(ConfigError, match=message):
        check_params_files(argv(path), 'plant')


def test_a_missing_or_binary_file_is_one_error(tmp_path):
    with pytest.raises(ConfigError, match='missing.yaml: cannot read'):
        check_params_files(argv(tmp_path / 'missing.yaml'), 'plant')
    binary = tmp_path / 'binary.yaml'
    binary.write_bytes(b'\x00\xab\xff' * 40)
    with pytest.raises(ConfigError, match='binary.yaml: not a text file'):
        check_params_files(argv(binary), 'plant')


def test_what_is_not_a_small_regular_file_is_refused_before_it_is_read(tmp_path):
    # Read whole, a link to /dev/zero took 22 GB before the kernel killed sus up; a FIFO
    # blocked it until someone wrote to it.
    zero = tmp_path / 'zero.yaml'
    zero.symlink_to('/dev/zero')
    with pytest.raises(ConfigError, match=r'zero.yaml: not a regular file \(a character device\)'):
        check_params_files(argv(zero), 'plant')
    fifo = tmp_path / 'fifo.yaml'
    os.mkfifo(fifo)
    with pytest.raises(ConfigError, match=r'fifo.yaml: not a regular file \(a FIFO\)'):
        check_params_files(argv(fifo), 'plant')
    folder = tmp_path / 'folder.yaml'
    folder.mkdir()
    with pytest.raises(ConfigError, match=r'folder.yaml: not a regular file \(a directory\)'):
        check_params_files(argv(folder), 'plant')
    large = tmp_path / 'large.yaml'
    large.write_text('plant:\n  ros__parameters:\n' + '    # a comment\n' * 100_000)
    with pytest.raises(ConfigError, match=r'large.yaml: more than 1048576 bytes \(1 MiB\)'):
        check_params_files(argv(large), 'plant')


@pytest.mark.parametrize('name', ['vehicle', 'controllers', 'roads', 'sensors', 'nodes'])
def test_the_projects_own_files_pass(name):
    for node in ('plant', 'road', 'controller'):
        check_params_files(argv(config_dir() / f'{name}.yaml'), node)


def test_parameters_of_other_nodes_and_ros_pass(tmp_path):
    path = tmp_path / 'shared.yaml'
    path.write_text(HEAD + '    use_sim_time: true\n    law: passive\n    vehicle:\n'
                           '      sprung_mass_kg: 21000.0\n    sensors:\n'
                           '      corner_accelerometer:\n        rate_hz: 500.0\n')
    check_params_files(argv(path), 'road')


def test_a_model_section_under_the_node_s_own_name_passes_the_node(tmp_path):
    # Valid ROS (the offline tools refuse it: they read model sections under /** only).
    path = tmp_path / 'own.yaml'
    path.write_text('/plant:\n  ros__parameters:\n    vehicle:\n      sprung_mass_kg: 2.1e4\n')
    check_params_files(argv(path), 'plant')


# rcl gives a node every section whose name, made absolute, matches its fully qualified
# name, each /* standing for one /name and /** for any number (rclpy's node.cpp).
@pytest.mark.parametrize('node', ['/*', '*', '/**/plant', '**/plant', '/**/*', '/**/**',
                                  'plant', '/plant'])
def test_a_key_under_any_name_rcl_gives_the_node_is_checked(tmp_path, node):
    path = tmp_path / 'wild.yaml'
    path.write_text(f"'{node}':\n  ros__parameters:\n    watchdog_timeout_step: 3\n")
    with pytest.raises(ConfigError, match=f'^{path}: watchdog_timeout_step: unknown parameter$'):
        check_params_files(argv(path), 'plant')


@pytest.mark.parametrize('node', ['/*/plant', '/ns/plant', '/ns/*', '/ns/**', '/**/road',
                                  '/plant/*', '/PLANT'])
def test_a_key_under_a_name_rcl_does_not_give_the_node_is_another_s(tmp_path, node):
    path = tmp_path / 'other.yaml'
    path.write_text(f"'{node}':\n  ros__parameters:\n    watchdog_timeout_step: 3\n")
    check_params_files(argv(path), 'plant')


def test_the_sections_rcl_gives_a_node_merge_in_the_file_s_order(tmp_path):
    from sus.config import load_params_file

    # As rclpy merges them: the last section naming the node wins, wildcard or not.
    path = tmp_path / 'order.yaml'
    path.write_text('plant:\n  ros__parameters: {mode: lockstep, run_id: a}\n'
                    '/*:\n  ros__parameters: {mode: realtime}\n'
                    '/ns/plant:\n  ros__parameters: {mode: none}\n'
                    '/**/plant:\n  ros__parameters: {run_id: b}\n')
    assert load_params_file(path, 'plant') == {'mode': 'realtime', 'run_id': 'b'}
    assert load_params_file(path, '/ns/plant') == {'mode': 'none', 'run_id': 'b'}
    assert load_params_file(path, '/ns/road') == {}
    assert load_params_file(path) == {}


@pytest.mark.parametrize('node', ['2plant', '/ns/pl*', '//plant', '/plant/', '***', '1'])
def test_a_node_name_rcl_cannot_read_is_one_error(tmp_path, node):
    # rcl would end the node with a traceback ("node name must not start with a number").
    path = tmp_path / 'names.yaml'
    path.write_text(f"'{node}':\n  ros__parameters:\n    mode: lockstep\n")
    with pytest.raises(ConfigError, match=f'^{path}: {re.escape(node)}: not a node name'):
        check_params_files(argv(path), 'plant')


def test_a_node_refuses_a_bad_params_file_before_ros_reads_it(tmp_path):
    # Every node starts through sus.nodes.main.run_node, which checks the files.
    node = 'road'
    import subprocess
    import sys

    path = tmp_path / 'typo.yaml'
    path.write_text(HEAD + '    vehicle:\n      sprung_mas_kg: 1.0\n')
    result = subprocess.run([sys.executable, '-m', f'sus.nodes.{node}', '--ros-args',
                             '--params-file', str(path)], capture_output=True, text=True,
                            timeout=60)
    assert result.returncode == 2
    assert result.stderr == f'{node}: error: {path}: vehicle.sprung_mas_kg: unknown parameter\n'
