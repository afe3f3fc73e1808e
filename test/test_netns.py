"""Plant and controller on two hosts: two network namespaces joined by a veth pair.

The road and the plant run in one namespace, the controller in the other; they discover
each other over DDS across the link (ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET, and each told
the other's address in ROS_STATIC_PEERS). The closed loop runs in lockstep; with tc netem
on the link, real-time runs show the delay in the latency the plant measures, and loss
beyond what the watchdog tolerates brings the fail-safe.

Without netem, a token bucket (tc tbf) that the link's traffic overflows drops what a
saturated link drops. Needs root, iproute2 (``ip``, ``tc``) and, for the netem tests, a
kernel with sch_netem; skipped, saying which is missing, where they are not. Traffic stays
on the veth pair.
"""

import os
import re
import shutil
import subprocess

import pytest

from sus.topics import ControllerStatus, LoopStatus

LOOP_KEYS, CONTROLLER_KEYS = LoopStatus.KEYS, ControllerStatus.KEYS

DOMAIN_ID = 113
DURATION_S = 3.0
WATCHDOG_STEPS = 3
PLANT_ADDRESS, CONTROLLER_ADDRESS = '10.200.1.1', '10.200.1.2'


def ip(*args, check=True):
    return subprocess.run(['ip', *args], capture_output=True, text=True, check=check)


def cannot_make_namespaces():
    """Why namespaces cannot be made here, or '' if they can."""
    if os.geteuid() != 0:
        return 'network namespaces need root'
    if not shutil.which('ip') or not shutil.which('tc'):
        return 'iproute2 (ip, tc) is not installed'
    probe = f'sus_probe_{os.getpid()}'
    made = ip('netns', 'add', probe, check=False)
    if made.returncode != 0:
        return f'ip netns add fails: {made.stderr.strip()}'
    ip('netns', 'del', probe, check=False)
    return ''


class Link:
    """Namespaces ``plant`` and ``controller`` of this test, joined by a veth pair."""

    def __init__(self):
        tag = os.getpid() % 100_000
        self.namespaces = {'plant': f'sus_plant_{tag}', 'controller': f'sus_ctrl_{tag}'}
        self.devices = {'plant': f'susp{tag}', 'controller': f'susc{tag}'}
        self.addresses = {'plant': PLANT_ADDRESS, 'controller': CONTROLLER_ADDRESS}

    def create(self):
        for namespace in self.namespaces.values():
            ip('netns', 'add', namespace)
        ip('link', 'add', self.devices['plant'], 'type', 'veth',
           'peer', 'name', self.devices['controller'])
        for side, namespace in self.namespaces.items():
            device = self.devices[side]
            ip('link', 'set', device, 'netns', namespace)
            ip('-n', namespace, 'addr', 'add', f'{self.addresses[side]}/24', 'dev', device)
            ip('-n', namespace, 'link', 'set', device, 'up')
            ip('-n', namespace, 'link', 'set', 'lo', 'up')
            # DDS discovery multicasts: route it over the link, the only one there is.
            ip('-n', namespace, 'route', 'add', '224.0.0.0/4', 'dev', device)

    def delete(self):
        for namespace in self.namespaces.values():
            ip('netns', 'del', namespace, check=False)   # takes its end of the veth along

    def shape(self, side, *qdisc):
        """Give the end of ``side`` the root qdisc ``qdisc`` (``tc qdisc add ... root``)."""
        subprocess.run(['ip', 'netns', 'exec', self.namespaces[side], 'tc', 'qdisc', 'add',
                        'dev', self.devices[side], 'root', *qdisc], check=True,
                       capture_output=True, text=True)

    def netem(self, *options):
        """Apply ``tc qdisc ... netem options`` to both ends; pytest.skip if unsupported."""
        for side, namespace in self.namespaces.items():
            done = subprocess.run(['ip', 'netns', 'exec', namespace, 'tc', 'qdisc', 'add',
                                   'dev', self.devices[side], 'root', 'netem', *options],
                                  capture_output=True, text=True)
            if done.returncode != 0:
                pytest.skip(f'tc netem is not available: {done.stderr.strip()} '
                            '(the kernel needs sch_netem)')

    def node(self, start_node, side, node, *ros_args):
        """Start ``node`` in the namespace of ``side``, discovering the other side."""
        other = 'controller' if side == 'plant' else 'plant'
        env = {'ROS_AUTOMATIC_DISCOVERY_RANGE': 'SUBNET',
               'ROS_STATIC_PEERS': self.addresses[other]}
        return start_node(node, DOMAIN_ID, *ros_args, env=env,
                          prefix=('ip', 'netns', 'exec', self.namespaces[side]))


@pytest.fixture
def link():
    reason = cannot_make_namespaces()
    if reason:
        pytest.skip(reason)
    made = Link()
    try:
        made.create()
        yield made
    finally:
        made.delete()


def run_loop(link, start_node, mode='realtime'):
    """A run across the link; the plant's summary as {key: value}."""
    link.node(start_node, 'controller', 'controller', '-p', 'law:=continuous_skyhook')
    plant = link.node(start_node, 'plant', 'plant', '-p', f'mode:={mode}',
                      '-p', f'duration_s:={DURATION_S}',
                      '-p', f'watchdog_timeout_steps:={WATCHDOG_STEPS}')
    link.node(start_node, 'plant', 'road')
    assert plant.wait(90.0) == 0, plant.output()
    output = plant.output()
    summary = {}
    for line in re.findall(r'\]: (?:run ended|controllers): (.*)', output):
        for pair in line.split(', '):
            key, _, value = pair.rpartition(' ')
            summary[key] = value
    return summary, output


def latency_p50_us(summary):
    return float(summary[LOOP_KEYS['latency_us']].split('/')[0])


@pytest.mark.timed
def test_closed_loop_across_namespaces(link, start_node):
    # In lockstep, every step's state and command cross the link, however loaded the
    # machine; the real-time runs below are the ones that judge timing.
    summary, output = run_loop(link, start_node, 'lockstep')
    n = round(DURATION_S * 1000)
    assert int(summary[LOOP_KEYS['steps']]) == n, output
    assert int(summary[LOOP_KEYS['command_timeouts']]) == 0, output
    assert int(summary[LOOP_KEYS['commands_received']]) >= n, output
    assert summary[CONTROLLER_KEYS['controller']] == '/controller', output
    print(f'latency across the veth: {summary[LOOP_KEYS["latency_us"]]} us')


@pytest.mark.timed
def test_netem_delay_shows_in_the_latency(link, start_node):
    link.netem('delay', '1ms')   # each way
    summary, output = run_loop(link, start_node)
    assert latency_p50_us(summary) > 2000.0, output
    print(f'latency with 1 ms each way: {summary[LOOP_KEYS["latency_us"]]} us')


@pytest.mark.timed
def test_netem_loss_brings_the_fail_safe(link, start_node):
    # 30 % each way: three answers in a row are lost many times a second.
    link.netem('loss', '30%')
    summary, output = run_loop(link, start_node)
    events = summary[CONTROLLER_KEYS['fail_safe_events']]
    assert int(events) > 0, output
    print(f'with 30 % loss each way: {events} fail-safe events, '
          f'{summary[CONTROLLER_KEYS["fail_safe_steps"]]} steps in fail-safe')


@pytest.mark.timed
def test_a_saturated_link_brings_the_fail_safe(link, start_node):
    # No netem needed: a token bucket of 1 Mbit/s on the plant's end passes a fraction of
    # the states (some 7 Mbit/s) and drops the rest, as a saturated link does; the
    # controller answers what reaches it, the watchdog trips on the gaps.
    link.shape('plant', 'tbf', 'rate', '1mbit', 'burst', '8kb', 'latency', '5ms')
    summary, output = run_loop(link, start_node)
    events = int(summary[CONTROLLER_KEYS['fail_safe_events']])
    received = int(summary[LOOP_KEYS['commands_received']])
    assert events > 0 and 0 < received < 0.9 * DURATION_S * 1000, output
    assert int(summary[LOOP_KEYS['steps']]) == round(DURATION_S * 1000), output
    print(f'through 1 Mbit/s: {received} commands received, {events} fail-safe events, '
          f'{summary[CONTROLLER_KEYS["fail_safe_steps"]]} steps in fail-safe')
