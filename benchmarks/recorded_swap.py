"""The recorded swap, end to end: a hand-started controller, ``sus switch`` to it, then its SIGKILL.

Runs ``sus up --mode realtime --record BAG`` (road, plant, continuous skyhook, recorder) on
a free domain; --start-at seconds into the run starts a second controller by hand, as a
user would (``python -m sus.nodes.controller --ros-args -r __node:=NAME -p law:=LAW -p
initial_state:=inactive``); --switch-after seconds later runs ``sus switch --to NAME``
and times it; --kill-after seconds after the switch returned SIGKILLs the new
controller. Then it reads the bag and prints what the issue "Headroom for the 1 kHz loop"
asks of this run: the switch's time, whether the swap happened and its gap, road samples
late, missed steps, the steps from the killed controller's last command to the fail-safe,
and the messages lost by the recording. It prints figures and checks nothing: the
machine's load decides them.

    python benchmarks/recorded_swap.py [--duration S] [--start-at S] [--switch-after S]
                                       [--kill-after S] [--law LAW] [--keep DIR]
"""

import argparse
import os
import re
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from sus.bag.published import compare
from sus.bag.reader import Bag
from sus.diagnostics import StatusWatcher
from sus.processes import ros_environment, stop
from sus.topics import COMMAND_TOPIC, DIAGNOSTICS_TOPIC, resolved

NAME = 'hand_started'
DOMAIN = re.compile(r'on ROS domain (\d+)')
RUNNING = 'running in realtime mode'
PATIENCE_S = 60.0
GOALS = ('goals: sus switch <= 1 s and the swap happened, gap <= 1 step, 0 road samples '
         'late, fail-safe <= 5 steps after the kill, 0 messages lost')


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--duration', type=float, default=20.0, metavar='S',
                        help='real-time run length [s] (default: %(default)s)')
    parser.add_argument('--start-at', type=float, default=9.0, metavar='S',
                        help='start of the second controller, from the plant running [s] '
                             '(default: %(default)s)')
    parser.add_argument('--switch-after', type=float, default=4.0, metavar='S',
                        help='from its start to sus switch [s] (default: %(default)s)')
    parser.add_argument('--kill-after', type=float, default=3.0, metavar='S',
                        help='from the switch\'s return to the SIGKILL [s] (default: '
                             '%(default)s)')
    parser.add_argument('--law', default='continuous_skyhook',
                        help='law of the second controller (default: %(default)s)')
    parser.add_argument('--keep', type=Path, metavar='DIR',
                        help='write the bag and the logs there (a new folder) instead of a '
                             'temporary one')
    args = parser.parse_args()
    if args.keep is not None:
        args.keep.mkdir(parents=True)
        run(args, args.keep)
    else:
        with tempfile.TemporaryDirectory() as folder:
            run(args, Path(folder))


def run(args, folder):
    bag = folder / 'bag'
    env = ros_environment()
    env.pop('ROS_DOMAIN_ID', None)   # sus up takes a free domain
    processes = {}
    logs = {name: folder / f'{name}.log' for name in ('up', NAME, 'switch')}
    outputs = {name: open(path, 'w') for name, path in logs.items()}
    processes['up'] = subprocess.Popen(
        [sys.executable, '-m', 'sus.cli.main', 'up', '--mode', 'realtime', '--duration',
         str(args.duration), '--record', str(bag)],
        env=env, stdout=outputs['up'], stderr=subprocess.STDOUT, start_new_session=True)
    try:
        domain = int(wait_for(logs['up'], DOMAIN, processes['up']).group(1))
        wait_for(logs['up'], re.compile(RUNNING), processes['up'])
        running_at = time.monotonic()
        env['ROS_DOMAIN_ID'] = str(domain)
        sleep_until(running_at + args.start_at)
        processes[NAME] = subprocess.Popen(
            [sys.executable, '-m', 'sus.nodes.controller', '--ros-args', '-r',
             f'__node:={NAME}', '-p', f'law:={args.law}', '-p', 'initial_state:=inactive'],
            env=env, stdout=outputs[NAME], stderr=subprocess.STDOUT, start_new_session=True)
        sleep_until(running_at + args.start_at + args.switch_after)
        started = time.monotonic()
        switch = subprocess.run(
            [sys.executable, '-m', 'sus.cli.main', 'switch', '--to', NAME, '--domain-id',
             str(domain)], env=env, stdout=outputs['switch'], stderr=subprocess.STDOUT)
        switch_s = time.monotonic() - started
        sleep_until(time.monotonic() + args.kill_after)
        killed_ns = time.time_ns()
        processes[NAME].send_signal(signal.SIGKILL)
        processes['up'].wait(timeout=args.duration + PATIENCE_S)
    finally:
        stop(processes)
        for output in outputs.values():
            output.close()
    print(f'sus switch (exit {switch.returncode}): {logs["switch"].read_text().strip()}')
    report(bag, domain, switch_s, killed_ns)


def report(bag, domain, switch_s, killed_ns):
    """Print the run's figures from ``bag``."""
    recorded = Bag(bag)
    watcher = StatusWatcher()
    trip = None   # the plant's first controller status with the fail-safe on after the kill
    last_loop_ns = 0   # when the plant's last loop status came: the run's end
    for entry, message in recorded.decoded([DIAGNOSTICS_TOPIC], tolerate_damage=True):
        for status in watcher.feed(message):
            if status is watcher.loop:
                last_loop_ns = entry.log_time_ns
            if (trip is None and entry.log_time_ns > killed_ns
                    and status is watcher.controller and status.fail_safe == 'engaged'):
                trip = status
    loop, controller = watcher.loop, watcher.controller
    # The killed controller reports none of its commands: they are not counted.
    counts = [c for c in compare(recorded) if c.topic != resolved(COMMAND_TOPIC)]
    lost = sum(c.lost for c in counts)
    published = sum(c.published for c in counts)
    print(f'run on ROS domain {domain}, {os.cpu_count()} CPUs')
    print(f'sus switch took {switch_s:.2f} s; swaps {controller.swaps}, last '
          f'{controller.last_swap or "none"}')
    print(f'plant: {loop.steps} steps, missed {loop.missed_steps}, lateness '
          f'p50/p99/p99.9/max {"/".join(f"{v:.0f}" for v in loop.lateness_us)} us, '
          f'commands in time {loop.commands_in_time_percent:.3f} %, road samples late '
          f'{loop.road_samples_late}, fail-safe events {controller.fail_safe_events}')
    if killed_ns > last_loop_ns:
        print('the kill came after the run had ended: give a longer --duration')
    elif trip is None:
        print('after the kill: no fail-safe seen')
    else:
        print(f'after the kill: fail-safe at step {trip.fail_safe_since_step}, '
              f'{trip.fail_safe_since_step - trip.command_step} steps after the step the '
              f'last command answered')
    print(f'recording: lost {lost} of the {published} messages the nodes published (the '
          f'commands not counted)' + ''.join(
        f'; {c.topic} {c.lost}' for c in counts if c.lost))
    print(GOALS)


def wait_for(log, pattern, process):
    """The first match of ``pattern`` in the file ``log`` (a Path) ``process`` writes;
    exits if ``process`` ends or PATIENCE_S passes first."""
    end = time.monotonic() + PATIENCE_S
    while time.monotonic() < end and process.poll() is None:
        match = pattern.search(log.read_text())
        if match:
            return match
        time.sleep(0.05)
    sys.exit(f'benchmark: no {pattern.pattern!r} from sus up:\n{log.read_text()}')


def sleep_until(deadline):
    time.sleep(max(deadline - time.monotonic(), 0.0))


if __name__ == '__main__':
    main()
