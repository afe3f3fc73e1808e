"""Plant and controller on two hosts: two network namespaces joined by a link.

The road and the plant run in one namespace, the controller in the other; they discover
each other over DDS across the link (ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET, and each told
the other's address in ROS_STATIC_PEERS). Over a veth pair the closed loop runs in
lockstep, and a token bucket (tc tbf) that the link's traffic overflows drops what a
saturated link drops. Over sus.delay_line (two TUN devices, the kernel needing no netem),
real-time runs show the link's delay in the latency the plant measures, and loss beyond
what the watchdog tolerates brings the fail-safe, from which the plant recovers.

Needs root, iproute2 (``ip``, ``tc``) and /dev/net/tun; skipped, saying which is missing,
where they are not. Traffic stays on the link.
"""

import os

import pytest

from sus.netns import Link, unavailable
from sus.nodes.plant_report import run_ended_values
from sus.topics import ControllerStatus, LoopStatus

LOOP_KEYS, CONTROLLER_KEYS = LoopStatus.KEYS, ControllerStatus.KEYS

DOMAIN_ID = 113
DURATION_S = 3.0
WATCHDOG_STEPS = 3


def made_link(delay_line=None):
    """The link of this test (through sus.delay_line with its options ``delay_line``),
    removed at the end; pytest.skip where it cannot be made."""
    reason = unavailable(delay_line is not None)
    if reason:
        pytest.skip(reason)
    link = Link(os.getpid() % 100_000, delay_line)
    try:
        link.create()
        yield link
    finally:
        print(link.delete())


@pytest.fixture
def link():
    yield from made_link()


@pytest.fixture
def delayed_link(request):
    """The link through sus.delay_line with the options of ``request.param``."""
    yield from made_link(request.param)


def start_on(link, start_node, side, node, *ros_args):
    """Start ``node`` in the namespace of ``side``, discovering the other side."""
    return start_node(node, DOMAIN_ID, *ros_args, env=link.environment(side),
                      prefix=link.prefix(side))


def run_loop(link, start_node, mode='realtime'):
    """A run across the link; the plant's summary as {key: value}."""
    start_on(link, start_node, 'controller', 'controller', '-p', 'law:=continuous_skyhook')
    plant = start_on(link, start_node, 'plant', 'plant', '-p', f'mode:={mode}',
                     '-p', f'duration_s:={DURATION_S}',
                     '-p', f'watchdog_timeout_steps:={WATCHDOG_STEPS}')
    start_on(link, start_node, 'plant', 'road')
    assert plant.wait(90.0) == 0, plant.output()
    output = plant.output()
    return run_ended_values(output), output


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
@pytest.mark.parametrize('delayed_link', [['--delay-ms', '1', '--jitter-ms', '0.1']],
                         indirect=True)
def test_the_link_delay_shows_in_the_latency(delayed_link, start_node):
    # In lockstep, where every answer counts however late: in real time one that comes
    # after the next state answers no state the plant still waits on.
    summary, output = run_loop(delayed_link, start_node, 'lockstep')   # 1 ms each way
    assert int(summary[LOOP_KEYS['command_timeouts']]) == 0, output
    assert latency_p50_us(summary) > 2000.0, output
    print(f'latency with 1 ms each way: {summary[LOOP_KEYS["latency_us"]]} us')


@pytest.mark.parametrize('delayed_link', [['--loss', '0.002']], indirect=True)
def test_in_lockstep_a_lossy_link_costs_time_not_steps(delayed_link, start_node):
    # The loops read best effort: what the link loses the plant asks for again (state k,
    # the /clock tick) every 100 ms, and the controller answers the state asked again.
    summary, output = run_loop(delayed_link, start_node, 'lockstep')
    n = round(DURATION_S * 1000)
    assert int(summary[LOOP_KEYS['steps']]) == n, output
    assert int(summary[LOOP_KEYS['command_timeouts']]) == 0, output


@pytest.mark.timed
@pytest.mark.parametrize('delayed_link', [['--loss', '0.05']], indirect=True)
def test_link_loss_brings_the_fail_safe_and_the_plant_recovers(delayed_link, start_node):
    # 5 % each way: about half the run in fail-safe (docs/deployment.md), in trips that end.
    summary, output = run_loop(delayed_link, start_node)
    events = int(summary[CONTROLLER_KEYS['fail_safe_events']])
    fail_safe_steps = int(summary[CONTROLLER_KEYS['fail_safe_steps']])
    n = round(DURATION_S * 1000)
    assert int(summary[LOOP_KEYS['steps']]) == n, output   # it kept stepping
    # A trip after the first is one after control came back: the plant recovered.
    assert events >= 2 and fail_safe_steps < n, output
    print(f'with 5 % loss each way: {events} fail-safe events, {fail_safe_steps} steps in '
          'fail-safe')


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
