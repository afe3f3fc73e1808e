"""SCHED_FIFO for a node's process: the loop's thread at the priority asked for, every thread
rclpy started before (DDS reception and events) one below it; the road below the plant and
the controller, above the recorder.
"""

import json
import os
import subprocess
import sys
import time

import pytest
from node_processes import ros_environment

from sus.config import config_dir, load_params_file
from sus.processes import RECORDER_PRIORITY

DOMAIN_ID = 191

PROBE = '''
import json, os, threading
import rclpy
from sus.nodes.realtime import other_threads, tune_process
rclpy.init()
node = rclpy.create_node('priority_probe')
fifo = tune_process(20)
def policy(tid):
    return [os.sched_getscheduler(tid), os.sched_getparam(tid).sched_priority]
print(json.dumps({'fifo': fifo, 'loop': policy(0),
                  'others': [policy(tid) for tid in other_threads()]}))
node.destroy_node()
rclpy.shutdown()
'''


def test_the_dds_threads_run_one_below_the_loop():
    result = subprocess.run([sys.executable, '-c', PROBE], env=ros_environment(DOMAIN_ID),
                            capture_output=True, text=True, timeout=60)
    assert result.returncode == 0, result.stderr
    report = json.loads(result.stdout.splitlines()[-1])
    if not report['fifo']:
        pytest.skip('SCHED_FIFO not permitted here (needs CAP_SYS_NICE)')
    assert report['loop'] == [os.SCHED_FIFO, 20]
    assert len(report['others']) >= 4   # rclpy's and Fast DDS's threads
    assert all(policy == [os.SCHED_FIFO, 19] for policy in report['others']), report


def default_priority(node):
    """The node's ``realtime_priority`` in config/nodes.yaml."""
    return load_params_file(config_dir() / 'nodes.yaml', node)['realtime_priority']


def scheduling(tid):
    return [os.sched_getscheduler(tid), os.sched_getparam(tid).sched_priority]


def test_the_road_runs_real_time_below_the_plant_and_the_controller(start_node):
    priority = default_priority('road')
    assert RECORDER_PRIORITY < priority < min(map(default_priority, ('plant', 'controller')))
    pid = start_node('road', DOMAIN_ID).process.pid
    end = time.monotonic() + 30.0   # its imports and its node first
    while scheduling(pid)[0] != os.SCHED_FIFO and time.monotonic() < end:
        time.sleep(0.1)
    if scheduling(pid)[0] != os.SCHED_FIFO:
        pytest.skip('SCHED_FIFO not permitted here (needs CAP_SYS_NICE)')
    time.sleep(0.5)   # tune_process moves its other threads just after its own
    others = [scheduling(int(tid)) for tid in os.listdir(f'/proc/{pid}/task')
              if int(tid) != pid]
    assert scheduling(pid) == [os.SCHED_FIFO, priority]
    assert len(others) >= 4 and all(policy == [os.SCHED_FIFO, priority - 1]
                                    for policy in others), others
