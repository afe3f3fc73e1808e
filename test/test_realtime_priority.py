"""SCHED_FIFO for a node's process: the loop's thread at the priority asked for, every thread
rclpy started before (DDS reception and events) one below it, DDS's sender of resends one
below and round-robin; the road below the plant and the controller, above the recorder.
"""

import json
import os
import subprocess
import sys
import time
from pathlib import Path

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
                  'others': {name: policy(tid) for tid, name in other_threads()}}))
node.destroy_node()
rclpy.shutdown()
'''


def probe_report(code, env=None):
    """The JSON the last line of Python ``code`` run in a process of its own prints; the
    test skipped if it says (``fifo``) that SCHED_FIFO was refused."""
    result = subprocess.run([sys.executable, '-c', code], env=env, capture_output=True,
                            text=True, timeout=60)
    assert result.returncode == 0, result.stderr
    report = json.loads(result.stdout.splitlines()[-1])
    if not report.get('fifo', True):
        pytest.skip('SCHED_FIFO not permitted here (needs CAP_SYS_NICE)')
    return report


def expected_place(name, priority):
    """[policy, priority] of the thread ``name`` of a process whose loop runs at
    ``priority``: one below it, DDS's sender of resends round-robin."""
    return [os.SCHED_RR if name.startswith('dds.asyn') else os.SCHED_FIFO, priority - 1]


def test_the_dds_threads_run_below_the_loop_the_sender_of_resends_round_robin():
    report = probe_report(PROBE, ros_environment(DOMAIN_ID))
    assert report['loop'] == [os.SCHED_FIFO, 20]
    others = report['others']
    assert {'dds.ev.0', 'dds.asyn.0.0'} <= set(others), others   # Fast DDS's threads
    assert others['dds.asyn.0.0'] == [os.SCHED_RR, 19]
    assert all(policy == expected_place(name, 20) for name, policy in others.items()), others


def default_priority(node):
    """The node's ``realtime_priority`` in config/nodes.yaml."""
    return load_params_file(config_dir() / 'nodes.yaml', node)['realtime_priority']


def scheduling(tid):
    return [os.sched_getscheduler(tid), os.sched_getparam(tid).sched_priority]


def thread_name(pid, tid):
    """The name of thread ``tid`` of process ``pid``, with its id (names repeat)."""
    return f"{(Path('/proc') / str(pid) / 'task' / str(tid) / 'comm').read_text().strip()} {tid}"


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
    others = {thread_name(pid, tid): scheduling(int(tid))
              for tid in os.listdir(f'/proc/{pid}/task') if int(tid) != pid}
    assert scheduling(pid) == [os.SCHED_FIFO, priority]
    assert len(others) >= 4 and all(policy == expected_place(name, priority)
                                    for name, policy in others.items()), others


def test_sus_switch_runs_real_time_below_the_recorder():
    """Beside the real-time nodes an ordinary process waits for CPU: a swap took 6-17 s."""
    from sus.cli.switch import PRIORITY

    assert 0 < PRIORITY < RECORDER_PRIORITY
    switch = subprocess.Popen(   # an empty domain: it waits for a plant, then gives up
        [sys.executable, '-m', 'sus.cli.main', 'switch', '--to', 'nobody', '--timeout', '5'],
        env=ros_environment(DOMAIN_ID), stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        end = time.monotonic() + 30.0
        while scheduling(switch.pid)[0] != os.SCHED_FIFO and time.monotonic() < end \
                and switch.poll() is None:
            time.sleep(0.05)
        if scheduling(switch.pid)[0] != os.SCHED_FIFO:
            pytest.skip('SCHED_FIFO not permitted here (needs CAP_SYS_NICE)')
        def threads():
            return {thread_name(switch.pid, tid): scheduling(int(tid))
                    for tid in os.listdir(f'/proc/{switch.pid}/task')
                    if int(tid) != switch.pid}

        # Its DDS threads inherit it, then go below it once its node is made (tool_node):
        # the sender round-robin says they have been placed.
        while time.monotonic() < end and not any(
                name.startswith('dds.asyn') and policy[0] == os.SCHED_RR
                for name, policy in threads().items()):
            time.sleep(0.05)
        placed = threads()
        assert any(name.startswith('dds.asyn') for name in placed), placed
        assert all(policy == expected_place(name, PRIORITY)
                   for name, policy in placed.items()), placed
        assert scheduling(switch.pid) == [os.SCHED_FIFO, PRIORITY]
    finally:
        switch.kill()
        switch.wait()


CHILD_PROBE = '''
import json, os, subprocess, sys
from sus.nodes.realtime import tune_process
fifo = tune_process(20, children_ordinary=True)
child = subprocess.run([sys.executable, '-c', 'import os; print(os.sched_getscheduler(0))'],
                       capture_output=True, text=True, check=True)
print(json.dumps({'fifo': fifo, 'self': os.sched_getscheduler(0) & ~os.SCHED_RESET_ON_FORK,
                  'child': int(child.stdout)}))
'''


def test_a_real_time_process_can_start_ordinary_children():
    """As sus up runs: real time, so that its node keeps discovering the run beside the
    loops for sus switch; the nodes and the recorder it starts set their own priorities,
    from an ordinary start."""
    report = probe_report(CHILD_PROBE)
    assert report == {'fifo': True, 'self': os.SCHED_FIFO, 'child': os.SCHED_OTHER}


def waiting_scheduling(start_node, mode):
    """The scheduling of a plant in ``mode`` once it waits for the road (after setting its
    priority, before it steps)."""
    plant = start_node('plant', DOMAIN_ID, '-p', f'mode:={mode}')
    end = time.monotonic() + 30.0
    while 'waiting for the road' not in plant.output() and time.monotonic() < end:
        time.sleep(0.1)
    assert 'waiting for the road' in plant.output(), plant.output()
    policy = scheduling(plant.process.pid)
    plant.stop()
    return policy


def test_a_lockstep_plant_runs_at_ordinary_priority(start_node):
    """Its time is simulated, and it goes flat out spinning on its readers: at SCHED_FIFO
    it held a CPU from everything else, another run's real-time nodes among them."""
    if waiting_scheduling(start_node, 'realtime') != [os.SCHED_FIFO, default_priority('plant')]:
        pytest.skip('SCHED_FIFO not permitted here (needs CAP_SYS_NICE)')
    assert waiting_scheduling(start_node, 'lockstep') == [os.SCHED_OTHER, 0]


def test_the_road_and_controller_of_a_lockstep_run_are_started_ordinary():
    from sus.bench.run import Controller, scenario_commands
    from sus.bench.suite import load_suite
    from sus.cli.main import build_parser
    from sus.cli.up import node_commands
    from sus.processes import ORDINARY_PRIORITY

    def ordinary(command):
        return any(command[i:i + 2] == list(ORDINARY_PRIORITY) for i in range(len(command)))

    suite = load_suite('quick')
    for mode in ('lockstep', 'realtime'):
        args = build_parser(['up']).parse_args(['up', '--mode', mode])
        benched = scenario_commands(suite.scenarios[0], suite, Controller.from_law('passive'),
                                    mode, 0.0, None, [], 'run')
        for commands in (node_commands(args, 'run'), benched):
            assert [ordinary(commands['road']), ordinary(commands['controller'])] == \
                [mode == 'lockstep'] * 2, commands
            assert not ordinary(commands['plant'])   # it sees its mode itself


def test_a_lockstep_controller_with_a_cpu_share_is_made_ordinary_once():
    from types import SimpleNamespace

    from sus.bench.run import Controller, scenario_commands
    from sus.bench.suite import load_suite
    from sus.processes import ORDINARY_PRIORITY

    suite = load_suite('quick')
    share = SimpleNamespace(wrap=lambda command: command)
    for mode in ('lockstep', 'realtime'):
        command = scenario_commands(suite.scenarios[0], suite, Controller.from_law('passive'),
                                    mode, 0.0, share, [], 'run')['controller']
        assert command.count(ORDINARY_PRIORITY[1]) == 1, command


ORDINARY_PROBE = '''
import json, os
from sus.nodes.realtime import at_ordinary_priority, tune_process
fifo = tune_process(20)
with at_ordinary_priority():
    inside = [os.sched_getscheduler(0), os.sched_getparam(0).sched_priority]
print(json.dumps({'fifo': fifo, 'inside': inside,
                  'after': [os.sched_getscheduler(0), os.sched_getparam(0).sched_priority]}))
'''


def test_long_work_of_a_real_time_thread_runs_at_ordinary_priority_then_it_is_put_back():
    """A controller configured at SCHED_FIFO beside a running plant (its law's kernel
    loaded, hundreds of ms) stalled the plant's loop 100 ms, twice."""
    report = probe_report(ORDINARY_PROBE)
    assert report['inside'] == [os.SCHED_OTHER, 0]
    assert report['after'] == [os.SCHED_FIFO, 20]


AWAKE_PROBE = '''
import json, os, struct
from sus.nodes.realtime import CPU_DMA_LATENCY, keep_cpus_awake

def latency():
    with open(CPU_DMA_LATENCY, 'rb') as device:
        return struct.unpack('i', device.read(4))[0]

fd = keep_cpus_awake()
held = latency()
os.close(fd)
print(json.dumps({'held': held}))
'''


def test_a_real_time_plant_keeps_the_cpus_awake_while_it_holds_its_request():
    """A CPU woken from idle for a deadline is late by its exit latency: p99 91 us idle,
    9 us with the CPUs kept awake, on the 2-core VM. (Its release, at the file's close, is
    the kernel's; another test's plant may hold the request meanwhile.)"""
    from sus.nodes.realtime import CPU_DMA_LATENCY

    if not os.access(CPU_DMA_LATENCY, os.W_OK):
        pytest.skip(f'{CPU_DMA_LATENCY} not writable here (needs root)')
    assert probe_report(AWAKE_PROBE) == {'held': 0}
