"""Swap gaps: controllers swapped back and forth many times while the plant runs in real time.

Starts road, plant and two controllers (passive active, onoff_skyhook inactive) as
processes, swaps between them --swaps times through the standard lifecycle services (as
``sus switch`` does), one every --interval seconds, and prints the gap the plant reports on
/diagnostics for each swap and their distribution, whole and from the new controller's first
command on (the rest is the outgoing controller falling behind before it). With --cli each
swap is a ``sus switch --to NODE`` process instead, and it prints how long each took, from
its start to its exit. It prints figures and checks nothing: the machine's load decides
them.

    python benchmarks/swap.py [--swaps N] [--interval S] [--handover state|hold] [--cli]
                              [--domain-id N] [--logs DIR]
"""

import argparse
import collections
import os
import re
import signal
import statistics
import subprocess
import sys
import time

from sus.diagnostics import StatusWatcher
from sus.topics import DIAGNOSTICS_DEPTH, DIAGNOSTICS_TOPIC

GOAL = 'goal: every gap <= 1 step'
CONTROLLERS = {'passive': 'active', 'onoff_skyhook': 'inactive'}
SWAP = re.compile(r'(\S+) -> (\S+) at step (\d+), gap (\d+) steps')


def start(name, args, env, logs):
    output = open(os.path.join(logs, f'{name}.log'), 'w') if logs else subprocess.DEVNULL
    node = 'controller' if name in CONTROLLERS else name
    return subprocess.Popen([sys.executable, '-m', f'sus.nodes.{node}', '--ros-args', *args],
                            env=env, stdout=output, stderr=subprocess.STDOUT,
                            start_new_session=True)


def stop(processes):
    for process in processes:
        if process.poll() is None:
            process.send_signal(signal.SIGINT)
    for process in processes:
        try:
            process.wait(10.0)
        except subprocess.TimeoutExpired:
            process.kill()
            process.wait()


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--swaps', type=int, default=30, metavar='N',
                        help='number of swaps (default: %(default)s)')
    parser.add_argument('--interval', type=float, default=1.0, metavar='S',
                        help='time between swaps [s] (default: %(default)s)')
    parser.add_argument('--handover', default='state', choices=('state', 'hold'))
    parser.add_argument('--cli', action='store_true',
                        help='swap with a sus switch process each time, and time it')
    parser.add_argument('--domain-id', type=int, default=190, metavar='N')
    parser.add_argument('--logs', metavar='DIR', help='write each node\'s log there')
    args = parser.parse_args()
    env = dict(os.environ, ROS_DOMAIN_ID=str(args.domain_id), PYTHONUNBUFFERED='1')
    env.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    os.environ.update(env)
    if args.logs:
        os.makedirs(args.logs, exist_ok=True)

    import rclpy
    from diagnostic_msgs.msg import DiagnosticArray
    from rclpy.experimental import EventsExecutor

    from sus.cli.switch import Switcher

    context = rclpy.Context()
    rclpy.init(context=context, domain_id=args.domain_id)
    node = rclpy.create_node('swap_benchmark', context=context)
    executor = EventsExecutor(context=context)
    executor.add_node(node)
    swaps = {}   # {step: (from, to, gap, steps of it after the new one's first command)}
    switch_s = []   # how long each sus switch took, with --cli [s]
    watcher = StatusWatcher()

    def on_diagnostics(message):
        watcher.feed(message)
        status = watcher.controller
        if status is not None and status.last_swap:
            old, new, step, gap = SWAP.match(status.last_swap).groups()
            before = status.last_swap_gap_before_first_command_steps
            swaps[int(step)] = (old, new, int(gap), int(gap) - before)

    node.create_subscription(DiagnosticArray, DIAGNOSTICS_TOPIC, on_diagnostics,
                             DIAGNOSTICS_DEPTH)
    switcher = Switcher(node, executor, timeout_s=30.0)   # a loaded machine starts slowly
    processes = [start(law, ['-r', f'__node:={law}', '-p', f'law:={law}',
                             '-p', f'initial_state:={state}', '-p', f'handover:={args.handover}'],
                       env, args.logs)
                 for law, state in CONTROLLERS.items()]
    try:
        for law, state in CONTROLLERS.items():
            if switcher.state(f'/{law}') != state:
                sys.exit(f'benchmark: /{law} did not come up {state}')
        processes.append(start('plant', [], env, args.logs))
        processes.append(start('road', [], env, args.logs))
        if not switcher.spin_until(lambda: watcher.loop is not None, 30.0):
            sys.exit('benchmark: the plant did not start')
        laws = list(CONTROLLERS)
        for i in range(args.swaps):
            switcher.spin_until(lambda: False, args.interval)
            old, new = laws[i % 2], laws[(i + 1) % 2]
            if not args.cli:
                switcher.switch(new, [old])
                continue
            started = time.monotonic()
            done = subprocess.run([sys.executable, '-m', 'sus.cli.main', 'switch', '--to', new],
                                  env=env, capture_output=True, text=True)
            switch_s.append(time.monotonic() - started)
            if done.returncode:
                sys.exit(f'benchmark: sus switch --to {new}: {done.stderr.strip()}')
        switcher.spin_until(lambda: len(swaps) >= args.swaps, 3.0)
    finally:
        stop(processes)
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown(context=context)

    reported = [swaps[step] for step in sorted(swaps)]
    print(f'{len(reported)} of {args.swaps} swaps reported, handover {args.handover}, '
          f'{os.cpu_count()} CPUs')
    for title, gaps in (('gaps', [gap for *_, gap, _ in reported]),
                        ('from the first command', [after for *_, after in reported])):
        counts = collections.Counter(gaps)
        print(f'  {title} [steps]: {gaps}')
        print('    distribution: ' + ', '.join(f'{gap}: {counts[gap]}' for gap in sorted(counts))
              + (f'; median {statistics.median(gaps):g}' if gaps else ''))
    if switch_s:
        print(f'  sus switch [s]: {", ".join(f"{s:.2f}" for s in switch_s)}; '
              f'median {statistics.median(switch_s):.2f}')
    last = watcher.loop
    if last is not None:
        latency = '/'.join(f'{v:.0f}' for v in last.latency_us)
        print(f'  plant: missed steps {last.missed_steps} of {last.steps}, '
              f'commands in time {last.commands_in_time_percent:.3f} %, '
              f'latency p50/p99/max {latency} us')
    print(GOAL)


if __name__ == '__main__':
    main()
