"""A run recorded by sus up --record: complete, analysable, replayable and playable."""

import subprocess
import sys
import time

import numpy as np
import pytest
from node_processes import ros_environment

from sus.bag.analyze import read_recording, run_model
from sus.bag.published import compare
from sus.bag.reader import Bag
from sus.config import load_law, load_model, load_road
from sus.processes import RECORDED_TOPICS
from sus.simulation import simulate
from sus.topics import APPLIED_TOPIC, COMMAND_TOPIC, ROAD_TOPIC, SUSPENSION_TOPIC, resolved

DURATION_S = 2.0
LAW = 'continuous_skyhook'


def sus(domain_id, *words, timeout=180):
    return subprocess.run([sys.executable, '-m', 'sus.cli.main', *words],
                          env=ros_environment(domain_id), capture_output=True, text=True,
                          timeout=timeout)


@pytest.fixture(scope='module')
def bag(tmp_path_factory):
    path = tmp_path_factory.mktemp('up') / 'run'
    result = sus(160, 'up', '--road', 'step', '--controller', LAW, '--mode', 'lockstep',
                 '--duration', str(DURATION_S), '--record', str(path), '--quiet')
    assert result.returncode == 0, result.stdout + result.stderr
    return path


def test_lockstep_recording_is_complete_and_equals_simulate(bag):
    recorded = Bag(bag)
    assert recorded.custom['mode'] == 'lockstep' and recorded.custom['law'] == LAW
    recording = read_recording(recorded, run_model(recorded))
    n = round(DURATION_S * 1000) + 1
    assert recording.run.time_s.size == n and recording.dropped_samples == 0
    assert list(recording.segments) == ['/controller']
    model, options = load_model()
    run = simulate(model, load_law(LAW, model.damper),
                   load_road('step', model.vehicle.axle_positions_m), DURATION_S, **options)
    for name, values in run.outputs.items():
        np.testing.assert_allclose(recording.run[name], values, rtol=0, atol=1e-9, err_msg=name)
    np.testing.assert_array_equal(recording.run.current_A[:-1], run.current_A[:-1])


def test_the_bag_holds_every_message_each_node_published(bag):
    counts = {count.topic: count for count in compare(Bag(bag))}
    # Every topic of the contract, reported by the node that publishes it.
    assert set(counts) == {topic.split(':')[0] for topic in RECORDED_TOPICS}
    n = round(DURATION_S * 1000)
    # One state and one /clock per step from 0 to n, state 0 also during the handshake;
    # damper/applied once per step; a command per state answered.
    assert counts[resolved(SUSPENSION_TOPIC)].published >= n + 1
    assert counts[resolved(APPLIED_TOPIC)].published == n
    assert counts[resolved(COMMAND_TOPIC)].published == n + 1
    assert counts[resolved(ROAD_TOPIC)].published >= n + 1
    for topic, count in counts.items():
        assert count.recorded == count.published, topic


def test_replay_test_passes_for_the_recorded_law_and_fails_for_another(bag):
    same = sus(161, 'replay-test', str(bag), '--controller', LAW)
    assert same.returncode == 0, same.stdout + same.stderr
    assert f'{round(DURATION_S * 1000)} samples compared, 0 unanswered' in same.stdout
    other = sus(161, 'replay-test', str(bag), '--controller', 'passive')
    assert other.returncode != 0
    assert 'FAILED: max current difference' in other.stdout + other.stderr


def test_play_republishes_the_recorded_messages(bag):
    import rclpy
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from sensor_msgs.msg import JointState

    recorded = {message.log_time_ns: message.data for message in Bag(bag).messages(
        [resolved(SUSPENSION_TOPIC)])}
    by_content = set(recorded.values())
    context = rclpy.Context()
    rclpy.init(context=context, domain_id=162)
    node = rclpy.create_node('play_probe', context=context)
    received = []
    node.create_subscription(JointState, SUSPENSION_TOPIC, received.append,
                             QoSProfile(depth=10000, reliability=ReliabilityPolicy.RELIABLE),
                             raw=True)
    player = subprocess.Popen([sys.executable, '-m', 'sus.cli.main', 'play', str(bag),
                               '--topics', resolved(SUSPENSION_TOPIC), '--delay', '3'],
                              env=ros_environment(162),
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        from rclpy.executors import SingleThreadedExecutor
        executor = SingleThreadedExecutor(context=context)
        executor.add_node(node)
        deadline = time.monotonic() + 60
        while player.poll() is None and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.05)
        for _ in range(20):
            executor.spin_once(timeout_sec=0.05)
        assert player.wait(10) == 0
    finally:
        if player.poll() is None:
            player.kill()
            player.wait()
        node.destroy_node()
        rclpy.try_shutdown(context=context)
    # Discovered during the delay: every message arrives, byte for byte.
    assert len(received) == len(recorded)
    assert all(bytes(message) in by_content for message in received)


def test_a_run_on_sensors_records_the_sensors_and_their_parameters(tmp_path):
    from sus.config import load_estimator, load_sensors
    from sus.processes import RECORDED_SENSOR_TOPICS
    from sus.simulation import simulate_on_sensors

    duration_s = 1.0
    path = tmp_path / 'sensors'
    result = sus(163, 'up', '--road', 'pitch_mode', '--controller', LAW, '--mode',
                 'lockstep', '--measurement', 'sensors', '--duration', str(duration_s),
                 '--record', str(path), '--quiet')
    assert result.returncode == 0, result.stdout + result.stderr
    recorded = Bag(path)
    assert recorded.custom['measurement'] == 'sensors'
    assert recorded.custom['sensors']['sensors.corner_accelerometer.rate_hz'] > 0
    counts = {count.topic: count for count in compare(recorded)}
    for topic in RECORDED_SENSOR_TOPICS:
        name = topic.split(':')[0]
        assert counts[name].published >= round(duration_s * 1000) + 1, name
        assert counts[name].recorded == counts[name].published, name
    # The controller answered its estimates: the commands of the offline run on sensors.
    model, options = load_model()
    run = simulate_on_sensors(model, load_law(LAW, model.damper),
                              load_road('pitch_mode', model.vehicle.axle_positions_m),
                              duration_s, load_sensors(1.0 / options['step_s']),
                              load_estimator(options['step_s']), **options)
    recording = read_recording(recorded, run_model(recorded))
    np.testing.assert_array_equal(recording.run.current_A[:-1], run.current_A[:-1])
