"""The offline tools read a params file's numbers as the nodes do: ROS 2's own parser (rcl,
through a node's parameter overrides) is the reference."""

import subprocess
import sys

import pytest
import yaml

from sus import params_yaml
from sus.config import ConfigError, default_files, load_law, load_model
from sus_controller.laws.skyhook import SKYHOOK_GAIN

DOMAIN_ID = 119
# Spellings of numbers and of what is not one, each as a params-file value.
SPELLINGS = ['10e3', '1.0e+4', '8e5', '1e-3', '-2E5', '+3e2', '.5', '5.', '10', '-7', '0',
             '1.5', '010', '0x1F', '.inf', '-.inf', '.nan', '1_000', '1:30', 'inf_x', '1e3x',
             'e3', '1_0e3', 'true', 'off', 'text', "'10e3'", '1e400', '-1.8e308', '1e-400',
             '1e-310', '0e-400', '0.0', '-0.0', '2.2250738585072014e-308']


def rcl_values(tmp_path, spellings):
    """{name: (type name, value)} that a node reads from a params file of ``spellings``."""
    names = [f'p{i}' for i in range(len(spellings))]
    path = tmp_path / 'numbers.yaml'
    path.write_text('/**:\n  ros__parameters:\n' + ''.join(
        f'    {name}: {spelling}\n' for name, spelling in zip(names, spellings, strict=True)))
    script = (
        'import rclpy\n'
        'from rclpy.node import Node\n'
        f'rclpy.init(args=["--ros-args", "--params-file", {str(path)!r}], '
        f'domain_id={DOMAIN_ID})\n'
        'node = Node("numbers", automatically_declare_parameters_from_overrides=True)\n'
        f'for name in {names!r}:\n'
        '    value = node.get_parameter(name).value\n'
        '    print(name, type(value).__name__, repr(value))\n'
        'node.destroy_node()\n'
        'rclpy.shutdown()\n')
    result = subprocess.run([sys.executable, '-c', script], capture_output=True, text=True,
                            timeout=60, check=True)
    return {name: (kind, value) for name, kind, value in
            (line.split(' ', 2) for line in result.stdout.splitlines())}


def test_numbers_are_read_as_rcl_reads_them(tmp_path):
    expected = rcl_values(tmp_path, SPELLINGS)
    assert expected['p0'] == ('float', '10000.0')   # the case this is about: rcl's double
    for i, spelling in enumerate(SPELLINGS):
        value = params_yaml.load(spelling)
        assert (type(value).__name__, repr(value)) == expected[f'p{i}'], spelling


def test_a_gain_written_as_ros_writes_it_loads(tmp_path):
    path = tmp_path / 'gains.yaml'
    path.write_text('/**:\n  ros__parameters:\n    continuous_skyhook:\n'
                    '      skyhook_gain_N_s_per_m: 30e3\n    vehicle:\n'
                    '      sprung_mass_kg: 2.1e4\n')
    model, _ = load_model(default_files('vehicle') + [path])
    assert model.vehicle.sprung_mass_kg == 21000.0
    law = load_law('continuous_skyhook', model.damper,
                   default_files('controllers') + [path])
    assert law.params[SKYHOOK_GAIN] == 30000.0


@pytest.mark.parametrize('text, value', [('1e-3', 0.001), ('10', 10), ('C', 'C')])
def test_a_command_line_value_is_read_as_ros_reads_it(text, value):
    from sus.cli.arguments import key_value

    assert key_value(f'name={text}') == ('name', value)


def test_a_recording_s_metadata_reads_numbers_as_its_command_line_does(tmp_path):
    from argparse import Namespace

    from sus.cli.record import _custom

    path = tmp_path / 'run.yaml'
    path.write_text('gain: 44e3\nnote: 1_000\n')
    custom = _custom(Namespace(metadata_file=path, metadata=[('mass', 2.2e4)]))
    assert (custom['gain'], custom['note'], custom['mass']) == (44000.0, '1_000', 22000.0)
    path.write_text('gain: [1\n')
    with pytest.raises(ConfigError, match=f'^{path}: not valid YAML'):
        _custom(Namespace(metadata_file=path, metadata=[]))


@pytest.mark.parametrize('text', ['!!int 1e3', '!!timestamp x', '[' * 2000, '[1'])
def test_what_yaml_cannot_build_is_one_line(tmp_path, text):
    import argparse

    from sus.cli.arguments import key_value
    from sus.config import read_yaml

    path = tmp_path / 'bad.yaml'
    path.write_text(text)
    with pytest.raises(ConfigError, match=f'^{path}: not valid YAML'):
        read_yaml(path)
    with pytest.raises(argparse.ArgumentTypeError, match='is not a YAML value'):
        key_value(f'name={text}')


@pytest.mark.parametrize('text, message', [
    ('a: 1\nb: 2\na: 3\n', "^duplicate key 'a' on line 3$"),
    # A section given twice: rcl merges the two, PyYAML would keep the second alone.
    ('/**:\n  ros__parameters:\n    vehicle:\n      sprung_mass_kg: 1.0\n'
     '    vehicle:\n      track_width_m: 2.0\n', "^duplicate key 'vehicle' on line 5$"),
    ('{x: 1, x: 2}', "^duplicate key 'x' on line 1$"),
])
def test_a_key_given_twice_is_refused(tmp_path, text, message):
    from sus.config import read_yaml

    with pytest.raises(yaml.YAMLError, match=message):
        params_yaml.load(text)
    path = tmp_path / 'twice.yaml'
    path.write_text(text)
    with pytest.raises(ConfigError, match=f'^{path}: not valid YAML: duplicate key [^\n]*$'):
        read_yaml(path)


@pytest.mark.parametrize('text', [
    'base: &b {x: 1, y: 2}\nmine:\n  <<: *b\n  x: 3\n',   # a merge
    'a: &a [1, 2]\nb: [*a, *a]\n',   # aliases of aliases: a file of 742 bytes took 4.3 GB
])
def test_an_alias_is_refused_as_rcl_refuses_it(text):
    with pytest.raises(yaml.YAMLError, match=r'an alias \(\*[ab]\): ROS 2 reads no aliases'):
        params_yaml.load(text)
