"""config/fastdds.xml: Fast DDS reads it without a word, every sus node and tool runs with
it unless the environment names a profile of its own, and a node killed is forgotten by the
others within the lease it sets."""

import ast
import os
import signal
import subprocess
import sys
import time
import xml.etree.ElementTree as ElementTree
from pathlib import Path

from sus.config import config_dir
from sus.fast_dds import FAST_DDS_PROFILES, FAST_DDS_PROFILES_VARIABLE
from sus.topics import SUSPENSION_TOPIC

PROFILES = config_dir() / FAST_DDS_PROFILES
A_PUBLISHER = ('import rclpy; from std_msgs.msg import String; rclpy.init(); '
               "rclpy.create_node('probe').create_publisher(String, 'probe', 10)")
# What a node started through run_node finds in its environment.
A_NODE = ('import os, sys; from sus.nodes.main import run_node\n'
          'from sus.fast_dds import FAST_DDS_PROFILES_VARIABLE\n'
          'def make(argv):\n'
          '    print(os.environ[FAST_DDS_PROFILES_VARIABLE]); sys.exit(0)\n'
          "run_node('probe', make, None)\n")


def run(code, **env):
    """``code`` in a Python of its own with ``env``; what it printed."""
    done = run_apart(code, **env)
    return done.stdout + done.stderr


def run_apart(code, **env):
    """``code`` in a Python of its own with ``env``, its stdout and stderr apart."""
    environment = {**os.environ, 'ROS_DOMAIN_ID': '208',
                   'ROS_AUTOMATIC_DISCOVERY_RANGE': 'LOCALHOST'}
    environment.pop(FAST_DDS_PROFILES_VARIABLE, None)
    environment.update(env)
    return subprocess.run([sys.executable, '-c', code], env=environment, capture_output=True,
                          text=True, timeout=60)


def test_fast_dds_reads_the_profile_without_a_word(tmp_path):
    assert run(A_PUBLISHER, **{FAST_DDS_PROFILES_VARIABLE: str(PROFILES)}) == ''
    # The check can fail: a profile with an element Fast DDS does not know.
    broken = tmp_path / 'broken.xml'
    broken.write_text(PROFILES.read_text().replace('heartbeatPeriod', 'heartbeatPeriodX'))
    assert 'XMLPARSER' in run(A_PUBLISHER, **{FAST_DDS_PROFILES_VARIABLE: str(broken)})


def test_its_log_lines_go_to_stderr_leaving_stdout_to_the_program():
    """By default Fast DDS writes its errors to stdout: a scorecard of sus bench --json that
    began with one was no JSON."""
    # Past domain 232 its ports are out of range: an error of its log, "... -> Function ...".
    past_the_ports = {FAST_DDS_PROFILES_VARIABLE: str(PROFILES), 'ROS_DOMAIN_ID': '233'}
    done = run_apart(A_PUBLISHER, **past_the_ports)
    assert ' -> Function ' in done.stderr, done.stderr
    assert ' -> Function ' not in done.stdout, done.stdout
    # The check can fail: Fast DDS's own settings.
    done = run_apart(A_PUBLISHER, ROS_DOMAIN_ID='233')
    assert ' -> Function ' in done.stdout, done.stdout


def test_every_node_runs_with_it_unless_the_environment_names_one(tmp_path):
    assert run(A_NODE).strip() == str(PROFILES)
    own = str(tmp_path / 'mine.xml')
    assert run(A_NODE, **{FAST_DDS_PROFILES_VARIABLE: own}).strip() == own


def calls(function, name):
    """Line numbers of the calls of ``name`` (a dotted name) in ``function`` (an ast node)."""
    return [node.lineno for node in ast.walk(function) if isinstance(node, ast.Call)
            and ast.unparse(node.func) == name]


def test_every_participant_of_the_package_is_made_with_it():
    """A participant that announces itself every 3 s (Fast DDS's default) is learnt of late
    by a node started beside it: sus up's node, sus switch's, sus bench's included, which
    tool_node makes."""
    package = Path(__file__).resolve().parents[1] / 'sus'
    made = []
    for path in sorted(package.rglob('*.py')):
        for function in ast.walk(ast.parse(path.read_text())):
            if isinstance(function, ast.FunctionDef) and (inits := calls(function, 'rclpy.init')):
                made.append(function.name)
                chosen = calls(function, 'use_fast_dds_profiles')
                assert chosen and min(chosen) < min(inits), f'{path}: {function.name}'
    assert {'run_node', 'tool_node'} <= set(made)
    tools = [path.relative_to(package).as_posix() for path in sorted(package.rglob('*.py'))
             if calls(ast.parse(path.read_text()), 'tool_node')]
    assert {'cli/up.py', 'cli/switch.py', 'bench/run.py'} <= set(tools)


def lease_s():
    """The participants' lease duration the profile sets [s]."""
    namespace = {'dds': 'http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles'}
    lease = ElementTree.parse(PROFILES).find('.//dds:leaseDuration', namespace)
    return (int(lease.find('dds:sec', namespace).text)
            + int(lease.find('dds:nanosec', namespace).text) * 1e-9)


def test_a_killed_node_is_forgotten_within_its_lease(start_node):
    """Until then each message to its readers costs the writer a failed try at the dead
    process's shared-memory port: a plant missed some 800 steps a second for the 20 s of
    Fast DDS's default lease (docs/deployment.md, "Transport")."""
    import rclpy
    from sensor_msgs.msg import JointState

    from sus.nodes.interface import WRITER_QOS

    assert 0 < lease_s() < 20   # Fast DDS: 20 s
    controller = start_node('controller', 220, '-p', 'law:=continuous_skyhook',
                            '-p', 'realtime_priority:=0')
    context = rclpy.Context()
    rclpy.init(context=context, domain_id=220)
    try:
        node = rclpy.create_node('plant_writer', context=context)
        publisher = node.create_publisher(JointState, SUSPENSION_TOPIC, WRITER_QOS)
        end = time.monotonic() + 30
        while publisher.get_subscription_count() == 0 and time.monotonic() < end:
            time.sleep(0.05)
        assert publisher.get_subscription_count() == 1, controller.output()
        controller.process.send_signal(signal.SIGKILL)
        killed = time.monotonic()
        while publisher.get_subscription_count() and time.monotonic() < killed + 30:
            time.sleep(0.05)
        # The lease counts from the last announcement, and expiry is checked once a lease.
        assert time.monotonic() - killed < 2 * lease_s() + 1.0
    finally:
        rclpy.try_shutdown(context=context)
