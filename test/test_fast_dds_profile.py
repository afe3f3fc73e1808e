"""config/fastdds.xml: Fast DDS reads it without a word, and every sus node runs with it
unless the environment names a profile of its own."""

import os
import subprocess
import sys

from sus.config import config_dir
from sus.nodes.main import FAST_DDS_PROFILES, FAST_DDS_PROFILES_VARIABLE

PROFILES = config_dir() / FAST_DDS_PROFILES
A_PUBLISHER = ('import rclpy; from std_msgs.msg import String; rclpy.init(); '
               "rclpy.create_node('probe').create_publisher(String, 'probe', 10)")
# What a node started through run_node finds in its environment.
A_NODE = ('import os, sys; from sus.nodes.main import run_node, FAST_DDS_PROFILES_VARIABLE\n'
          'def make(argv):\n'
          '    print(os.environ[FAST_DDS_PROFILES_VARIABLE]); sys.exit(0)\n'
          "run_node('probe', make, None)\n")


def run(code, **env):
    """``code`` in a Python of its own with ``env``; what it printed (Fast DDS logs to
    stdout)."""
    environment = {**os.environ, 'ROS_DOMAIN_ID': '208',
                   'ROS_AUTOMATIC_DISCOVERY_RANGE': 'LOCALHOST'}
    environment.pop(FAST_DDS_PROFILES_VARIABLE, None)
    environment.update(env)
    done = subprocess.run([sys.executable, '-c', code], env=environment, capture_output=True,
                          text=True, timeout=60)
    return done.stdout + done.stderr


def test_fast_dds_reads_the_profile_without_a_word(tmp_path):
    assert run(A_PUBLISHER, **{FAST_DDS_PROFILES_VARIABLE: str(PROFILES)}) == ''
    # The check can fail: a profile with an element Fast DDS does not know.
    broken = tmp_path / 'broken.xml'
    broken.write_text(PROFILES.read_text().replace('heartbeatPeriod', 'heartbeatPeriodX'))
    assert 'XMLPARSER' in run(A_PUBLISHER, **{FAST_DDS_PROFILES_VARIABLE: str(broken)})


def test_every_node_runs_with_it_unless_the_environment_names_one(tmp_path):
    assert run(A_NODE).strip() == str(PROFILES)
    own = str(tmp_path / 'mine.xml')
    assert run(A_NODE, **{FAST_DDS_PROFILES_VARIABLE: own}).strip() == own
