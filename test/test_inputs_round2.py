"""Inputs refused in one line before anything starts or is written half (second round): a
sus up run shorter than one plant step, --set names with spaces and empty values, analyze
outputs that cannot be written (a name too long, a full disk), and the recorder node's
topics (as sus record refuses them)."""

import argparse
import errno
import shutil
import subprocess
import sys

import pytest
from node_processes import ros_environment
from test_bag_defects import _plant_bag

import sus.cli.up
from sus.cli.arguments import key_value
from sus.cli.main import main

#: The domain of a recorder node, should it start after all.
DOMAIN_ID = 193


@pytest.fixture
def nothing_starts(monkeypatch):
    """sus up's run, should the checks before it let it through: recorded, never started."""
    started = []
    monkeypatch.setattr(sus.cli.up, '_run', lambda args, teardown: started.append(args) or 0)
    monkeypatch.setenv('ROS_DOMAIN_ID', str(DOMAIN_ID))
    return started


# -- sus up --duration -----------------------------------------------------------------


@pytest.mark.parametrize('mode', ['lockstep', 'realtime'])
@pytest.mark.parametrize('duration', ['0.0001', '1e-320', '0.0009'])
def test_sus_up_refuses_a_run_shorter_than_one_plant_step(capsys, nothing_starts, mode,
                                                          duration):
    assert main(['up', '--mode', mode, '--duration', duration]) == 2
    assert capsys.readouterr().err == (
        f'sus up: error: --duration: {float(duration):.12g} s is shorter than one plant '
        f'step (0.001 s)\n')
    assert not nothing_starts


def test_sus_up_reads_the_plant_step_from_its_params_files(capsys, nothing_starts, tmp_path):
    params = tmp_path / 'slow.yaml'
    params.write_text('/**:\n  ros__parameters:\n    plant:\n      rate_hz: 250.0\n')
    assert main(['up', '--params-file', str(params), '--duration', '0.003']) == 2
    assert capsys.readouterr().err == \
        'sus up: error: --duration: 0.003 s is shorter than one plant step (0.004 s)\n'
    assert not nothing_starts
    assert main(['up', '--params-file', str(params), '--duration', '0.004']) == 0
    assert len(nothing_starts) == 1


@pytest.mark.parametrize('duration', ['0', '0.001', '2'])
def test_sus_up_takes_a_run_of_a_step_or_more_or_endless(nothing_starts, duration):
    assert main(['up', '--duration', duration]) == 0
    assert [args.duration for args in nothing_starts] == [float(duration)]


# -- --set NAME=VALUE ------------------------------------------------------------------


def test_spaces_around_a_name_are_dropped():
    assert key_value('height_m = 0.2') == ('height_m', 0.2)
    assert key_value(' speed_m_per_s=15') == ('speed_m_per_s', 15)


@pytest.mark.parametrize('text, message', [
    ('height_m=', "'height_m=' has no value"),
    ('height_m=  ', "'height_m=  ' has no value"),
    ('height m=1', "'height m=1': 'height m' is not a name (it holds a space)"),
    (' =1', "' =1' is not of the form name=value"),
])
def test_a_name_with_a_space_or_no_value_is_refused(text, message):
    with pytest.raises(argparse.ArgumentTypeError) as error:
        key_value(text)
    assert str(error.value) == message


def test_simulate_takes_a_set_with_spaces_and_refuses_an_empty_one(capsys):
    argv = ['simulate', '--road', 'bump', '--controller', 'passive', '--duration', '0.05',
            '--json']
    assert main([*argv, '--set', 'height_m = 0.2']) == 0
    capsys.readouterr()
    with pytest.raises(SystemExit) as stop:
        main([*argv, '--set', 'height_m='])
    assert stop.value.code == 2
    err = capsys.readouterr().err
    assert err.splitlines()[-1] == \
        "sus simulate: error: argument --set: 'height_m=' has no value"
    assert 'roads.yaml' not in err


# -- sus analyze --out -----------------------------------------------------------------


@pytest.fixture(scope='module')
def plant_file(tmp_path_factory):
    """One .mcap file of the plant's topics."""
    folder = _plant_bag(tmp_path_factory.mktemp('bags') / 'plant', n=3000)
    return folder / 'plant_0.mcap'


def test_analyze_of_a_bag_whose_name_is_too_long_for_its_plots_is_one_line(
        plant_file, tmp_path, capsys):
    bag = tmp_path / ('b' * 245 + '.mcap')   # 250 characters, the plots' names 259
    shutil.copy(plant_file, bag)
    out = tmp_path / 'out'
    assert main(['analyze', str(bag), '--out', str(out)]) == 2
    err = capsys.readouterr().err
    assert err.count('\n') == 1 and err.startswith('sus analyze: error: --out: cannot write ')
    assert err.endswith(': File name too long\n'), err
    assert list(out.iterdir()) == []


def test_analyze_on_a_full_disk_is_one_line_leaving_no_part_written(
        plant_file, tmp_path, capsys, monkeypatch):
    from matplotlib.figure import Figure

    out = tmp_path / 'out'
    assert main(['analyze', str(plant_file), '--out', str(out)]) == 0
    capsys.readouterr()
    plots = sorted(out.glob('*.png'))
    assert len(plots) == 3
    before = {path: path.read_bytes() for path in plots}

    def disk_full(figure, path, **options):
        with open(path, 'wb') as stream:
            stream.write(b'\x89PNG cut')
        raise OSError(errno.ENOSPC, 'No space left on device', str(path))

    monkeypatch.setattr(Figure, 'savefig', disk_full)
    assert main(['analyze', str(plant_file), '--out', str(out)]) == 2
    err = capsys.readouterr().err
    assert err.count('\n') == 1 and err.startswith('sus analyze: error: --out: cannot write ')
    assert err.endswith(': No space left on device\n'), err
    # Each plot written whole or not at all: the earlier ones are left as they were.
    assert {path: path.read_bytes() for path in plots} == before
    assert sorted(out.glob('.*')) == []


# -- the recorder node's topics --------------------------------------------------------


def test_the_recorder_node_refuses_its_bad_topics_in_one_line(tmp_path):
    bag = tmp_path / 'rz8'
    done = subprocess.run(
        [sys.executable, '-m', 'sus.nodes.recorder', '--ros-args', '-p', f'output:={bag}',
         '-p', "topics:=['not a topic!', '/x:sensor_msgs/msg/NoSuch', '/fine']"],
        env=ros_environment(DOMAIN_ID), capture_output=True, text=True, timeout=60,
        cwd=tmp_path)
    assert done.returncode == 2, done
    assert done.stderr.splitlines() == [
        "recorder: error: topics: 'not a topic!' is not a topic name: topic name must not "
        "contain characters other than alphanumerics, '_', '~', '{', or '}'; /x: "
        "'sensor_msgs/msg/NoSuch' is not an installed message type (module 'sensor_msgs.msg' "
        "has no attribute 'NoSuch')"], done.stderr
    assert not bag.exists()


def test_the_recorder_node_expands_names_under_its_own_name():
    from sus.nodes.recorder import checked_topics

    assert checked_topics(['~/c', 'd'], 'rec', '/ns') == (['/ns/rec/c', '/ns/d'], [])
