"""sus replay-test's harness asks again for an answer lost on the way, as the plant does,
and ends at once when its controller ends or stops answering."""

import contextlib
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from sus.nodes import replayer
from sus.topics import SUSPENSION_TOPIC

DOMAIN_ID = 201


class LossyLink:
    """A harness and an executor over a link that loses the first ``lost`` publications of
    a sample; the controller answers each one that arrives."""

    def __init__(self, lost):
        self.lost = lost
        self.published = 0
        self.answers = {}

    def publish(self, messages):
        self.published += 1
        if self.published > self.lost:
            self.answers[messages[0][1]] = 'answer'

    def spin_once(self, timeout_sec):
        pass


@pytest.fixture(autouse=True)
def quick(monkeypatch):
    """Asked again every ms."""
    monkeypatch.setattr(replayer, 'REPEAT_S', 0.001)


def going():
    return True


def test_a_sample_lost_on_the_way_is_sent_again_until_answered():
    link = LossyLink(lost=2)
    assert replayer._ask(link, link, 7, [(SUSPENSION_TOPIC, 7)], timeout_s=5.0,
                          going=going)
    assert link.published == 3 and link.answers == {7: 'answer'}


def test_a_sample_never_answered_is_given_up_after_the_timeout():
    link = LossyLink(lost=10**9)
    assert not replayer._ask(link, link, 7, [(SUSPENSION_TOPIC, 7)], timeout_s=0.05,
                              going=going)
    assert 10 <= link.published <= 60 and link.answers == {}


def test_a_sample_is_given_up_at_once_when_the_controller_has_ended():
    link = LossyLink(lost=10**9)
    started = time.monotonic()
    assert not replayer._ask(link, link, 7, [(SUSPENSION_TOPIC, 7)], timeout_s=60.0,
                             going=lambda: False)
    assert link.published == 0 and time.monotonic() - started < 1.0


@pytest.fixture(scope='module')
def recorded(model_and_options, tmp_path_factory):
    """An offline bag of on-off skyhook over 20 s: 20 001 samples, far more than a replay
    gets through before its controller is stopped."""
    from sus.bag.describe import describe
    from sus.bag.offline import write_run_bag
    from sus.config import load_law, load_road
    from sus.simulation import simulate

    model, options = model_and_options
    run = simulate(model, load_law('onoff_skyhook', model.damper),
                   load_road('pitch_mode', model.vehicle.axle_positions_m), 20.0, **options)
    path = tmp_path_factory.mktemp('replay') / 'run'
    write_run_bag(run, path, describe('offline', 'pitch_mode', controllers=['onoff_skyhook'],
                                      law='onoff_skyhook'))
    return path


def _child(pid, timeout_s=60.0):
    """The PID of the first child of process ``pid``, once it has one."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        children = Path(f'/proc/{pid}/task/{pid}/children').read_text().split()
        if children:
            return int(children[0])
        time.sleep(0.05)
    pytest.fail('sus replay-test started no controller')


def _wait_for_commands(count, timeout_s=60.0):
    """Wait until ``count`` commands have been heard on DOMAIN_ID: the controller answers."""
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.qos import qos_profile_sensor_data
    from sensor_msgs.msg import JointState

    from sus.bag.topics import COMMAND

    heard = []
    context = rclpy.Context()
    rclpy.init(context=context, domain_id=DOMAIN_ID)
    try:
        node = rclpy.create_node('command_probe', context=context)
        node.create_subscription(JointState, COMMAND, heard.append, qos_profile_sensor_data)
        executor = SingleThreadedExecutor(context=context)
        executor.add_node(node)
        deadline = time.monotonic() + timeout_s
        while len(heard) < count and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.1)
        executor.shutdown()
        node.destroy_node()
    finally:
        rclpy.try_shutdown(context=context)
    assert len(heard) >= count, 'the controller did not answer'


@pytest.mark.parametrize('stop, said', [
    (signal.SIGKILL, 'the controller node (onoff_skyhook) was killed by SIGKILL'),
    (signal.SIGSTOP, 'the controller node (onoff_skyhook) answered none of the last 5 '
                     'samples'),
])
def test_a_controller_that_ends_or_stops_answering_ends_the_replay_at_once(
        recorded, stop, said):
    from node_processes import ros_environment

    test = subprocess.Popen([sys.executable, '-m', 'sus.cli.main', 'replay-test',
                             str(recorded), '--controller', 'onoff_skyhook', '--timeout',
                             '0.2'], env=ros_environment(DOMAIN_ID), stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    try:
        controller = _child(test.pid)
        _wait_for_commands(100)
        os.kill(controller, stop)
        stopped = time.monotonic()
        out, err = test.communicate(timeout=60)
        took_s = time.monotonic() - stopped
    finally:
        if test.poll() is None:
            test.kill()
            test.wait()
        if stop == signal.SIGSTOP:
            with contextlib.suppress(ProcessLookupError):
                os.kill(controller, signal.SIGKILL)
    assert test.returncode == 1, out + err
    lines = out.splitlines()
    assert lines[-1].startswith(f'FAILED: {said}'), out + err
    compared = int(lines[0].split()[0])
    assert 0 < compared < 20_000 and ' samples compared, ' in lines[0]
    # 5 samples of 0.2 s unanswered, then 5 s for the stopped controller to end on SIGINT.
    assert took_s < 10.0
