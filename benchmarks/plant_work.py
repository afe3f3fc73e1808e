"""What a step of the plant's 1 Hz work costs its loop (sus.nodes.plant_report.PlantReport):
the graph looked at, both statuses built and published to a matched reader, the events
logged, done a part a step as the plant's loop calls ``work``.

Each second of the benchmark, the controller trips the watchdog and resumes ``--trips``
times, so that the log has lines to write. Prints the time of each step's part (median,
90th percentile, maximum) and of each second's whole work. No SCHED_FIFO: the figures are
the work's, not the scheduler's.
Usage: python benchmarks/plant_work.py [--seconds N] [--trips N] [--domain-id N]
"""

import argparse
import os
import time

import numpy as np

STEP_NS = 1_000_000


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--seconds', type=int, default=30, help='seconds of 1 Hz work')
    parser.add_argument('--trips', type=int, default=3,
                        help='watchdog trips and resumptions a second (lines to log)')
    parser.add_argument('--domain-id', type=int, default=int(os.environ.get('ROS_DOMAIN_ID', 0)))
    args = parser.parse_args()

    import rclpy
    from diagnostic_msgs.msg import DiagnosticArray
    from rclpy.executors import SingleThreadedExecutor
    from sensor_msgs.msg import JointState

    from sus.nodes.arbiter import Arbiter
    from sus.nodes.graph import WATCHED_TOPICS
    from sus.nodes.plant_report import PlantReport
    from sus.topics import CORNER_NAMES, DIAGNOSTICS_TOPIC

    rclpy.init(domain_id=args.domain_id)
    node = rclpy.create_node('plant')
    for topic in WATCHED_TOPICS:   # writers for the graph to list
        if topic != DIAGNOSTICS_TOPIC:
            node.create_publisher(JointState, topic, 10)
    diagnostics = node.create_publisher(DiagnosticArray, DIAGNOSTICS_TOPIC, 10)
    received = []
    node.create_subscription(DiagnosticArray, DIAGNOSTICS_TOPIC, received.append, 10)
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    arbiter = Arbiter(STEP_NS, 3, 1.0, current_max_A=2.0, lockstep=False)
    now = {'ns': 0}
    report = PlantReport(node, diagnostics, JointState().header.stamp, 'realtime',
                         STEP_NS / 1e9, arbiter, clock=lambda: now['ns'])
    rng = np.random.default_rng(0)
    parts, seconds = [], []
    k = 0
    for _ in range(args.seconds):
        # A second of steps: lateness and latency counted, the controller silent for
        # 5 steps ``trips`` times.
        silent = set(rng.choice(np.arange(10, 990, 10), args.trips, replace=False))
        for j in range(1000):
            now['ns'] = k * STEP_NS
            arbiter.state_sent(k, now['ns'])
            if not any(start <= j < start + 5 for start in silent):
                arbiter.offer('/controller', k * STEP_NS, list(CORNER_NAMES), [0.5] * 8, [],
                              now['ns'] + 200_000)
            arbiter.select(k)
            report.counters.state_out(int(rng.exponential(3_000)), STEP_NS)
            report.counters.answered(int(200_000 + rng.exponential(50_000)))
            report.counters.stepped()
            if arbiter.events:
                report.events()
            k += 1
        report.each_second()
        whole = 0
        while report.pending:
            start = time.perf_counter_ns()
            report.work()
            took = time.perf_counter_ns() - start
            parts.append(took)
            whole += took
        seconds.append(whole)
        executor.spin_once(timeout_sec=0.01)   # the reader takes the statuses
    parts_us, seconds_us = np.array(parts) / 1e3, np.array(seconds) / 1e3
    print(f'{args.seconds} s of 1 Hz work, {args.trips} watchdog trips a second; '
          f'{len(received)} status messages received')
    print(f'  a step\'s part: {len(parts_us) / args.seconds:.0f} parts a second, '
          f'p50/p90/max {np.median(parts_us):.0f}/{np.percentile(parts_us, 90):.0f}/'
          f'{parts_us.max():.0f} us')
    print(f'  a second\'s work: p50/max {np.median(seconds_us):.0f}/{seconds_us.max():.0f} us')
    node.destroy_node()
    rclpy.shutdown()


if __name__ == '__main__':
    main()
