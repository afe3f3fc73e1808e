"""What sus record and sus play refuse before anything starts, in one line each (exit 2): a
topic name the ROS 2 name rules break, a message type not installed, a real-time priority
out of its range (said as a range), a NaN or infinite --delay or --start-offset."""

import subprocess
import sys

import pytest
from node_processes import ros_environment

from sus.cli.main import main

#: The domain of sus record, should it start after all.
DOMAIN_ID = 192


def _record(cwd, *words):
    return subprocess.run([sys.executable, '-m', 'sus.cli.main', 'record', *map(str, words)],
                          env=ros_environment(DOMAIN_ID), capture_output=True, text=True,
                          timeout=30, cwd=cwd)


def test_an_invalid_topic_name_and_an_unknown_type_are_refused_one_line_each(tmp_path):
    done = _record(tmp_path, '-o', tmp_path / 'rz7', 'not a topic!',
                   '/x:sensor_msgs/msg/NoSuch')
    assert done.returncode == 2, done
    assert done.stderr.splitlines() == [
        "sus record: error: 'not a topic!' is not a topic name: topic name must not contain "
        "characters other than alphanumerics, '_', '~', '{', or '}'",
        "sus record: error: /x: 'sensor_msgs/msg/NoSuch' is not an installed message type "
        "(module 'sensor_msgs.msg' has no attribute 'NoSuch')"], done.stderr
    assert not done.stdout
    assert not (tmp_path / 'rz7').exists()   # nothing started, no bag


@pytest.mark.parametrize('topic, why', [
    ('/a//b', "'/a//b' is not a topic name: topic name must not contain repeated '/'"),
    ('/x/', "'/x/' is not a topic name: topic name must not end with a forward slash"),
    ('/1x', "'/1x' is not a topic name: topic name token must not start with a number"),
    ('/x:nopkg/msg/X', "/x: 'nopkg/msg/X' is not an installed message type (No module "
                       "named 'nopkg')"),
    ('/x:Header', "/x: 'Header' is not an installed message type ('Header' is not a message "
                  "type name of the form pkg/msg/Type)"),
])
def test_each_refusal_names_its_rule(topic, why):
    from sus.nodes.recorder import checked_topics

    assert checked_topics([topic]) == ([], [why])


def test_valid_names_are_expanded_as_the_recorders_node_would():
    from sus.nodes.recorder import checked_topics

    assert checked_topics(['/a', 'b', '~/c', '/d:std_msgs/msg/Header', 'e:std_msgs/Header']) \
        == (['/a', '/b', '/recorder/c', '/d:std_msgs/msg/Header', '/e:std_msgs/Header'], [])


def _usage_error(capsys, *words):
    with pytest.raises(SystemExit) as stop:
        main(list(words))
    assert stop.value.code == 2
    return capsys.readouterr().err.splitlines()[-1]


def test_a_realtime_priority_out_of_range_is_said_as_the_range(capsys):
    assert _usage_error(capsys, 'record', '--realtime-priority', '200') == (
        "sus record: error: argument --realtime-priority: '200' is not in the valid range "
        "(0 to 99)")
    assert _usage_error(capsys, 'record', '--realtime-priority', 'x').endswith(
        "'x' is not an integer")


@pytest.mark.parametrize('option', ['--delay', '--start-offset'])
@pytest.mark.parametrize('value', ['nan', 'inf', '-inf', '-1'])
def test_play_refuses_a_time_that_is_not_one(capsys, option, value):
    assert _usage_error(capsys, 'play', 'bag', f'{option}={value}') == (
        f"sus play: error: argument {option}: '{value}' is not in the valid range "
        f"(finite, >= 0.0)")
