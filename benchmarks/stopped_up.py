"""Whether `sus up` stopped (SIGSTOP, as Ctrl-Z does) hears its run again once continued.

Runs `sus up --duration D` --tries times, stops it --stop-at seconds after its plant runs in
real time, continues it --stop seconds later, and prints per try when, after the stop, its
first progress line of a later second came, and how the run ended. Past the lease (5 s,
config/fastdds.xml) the nodes forget a stopped participant. It prints figures and checks
nothing: the machine's load decides them.

    python benchmarks/stopped_up.py [--tries N] [--stop S] [--duration S] [--domain-id N]
"""

import argparse
import os
import re
import signal
import subprocess
import sys
import time

from sus.processes import ros_environment

PROGRESS = re.compile(r'^\[sim ([\d.]+) s\]')


def one_try(args):
    """(seconds from the continue to the first progress line of a later second, None if
    none came; sus up's exit status; its last line)."""
    up = subprocess.Popen(
        [sys.executable, '-m', 'sus.cli.main', 'up', '--domain-id', str(args.domain_id),
         '--road', 'bump', '--controller', 'passive', '--duration', str(args.duration)],
        env=ros_environment(args.domain_id), stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT, text=True, start_new_session=True)
    try:
        for line in up.stdout:
            if 'running in realtime mode' in line:
                break
        time.sleep(args.stop_at)
        os.kill(up.pid, signal.SIGSTOP)
        time.sleep(args.stop)
        os.kill(up.pid, signal.SIGCONT)
        continued = time.monotonic()
        later = args.stop_at + args.stop + 1.0   # a second the stop did not hold
        heard, last = None, ''
        for line in up.stdout:
            last = line.rstrip()
            found = PROGRESS.match(line)
            if heard is None and found and float(found[1]) >= later:
                heard = time.monotonic() - continued
        return heard, up.wait(), last
    finally:
        if up.poll() is None:
            up.kill()
            up.wait()


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--tries', type=int, default=5)
    parser.add_argument('--stop', type=float, default=12.0, metavar='S',
                        help='how long sus up is stopped [s] (default: %(default)s)')
    parser.add_argument('--stop-at', type=float, default=2.0, metavar='S',
                        help='when, after the run starts [s] (default: %(default)s)')
    parser.add_argument('--duration', type=float, default=30.0, metavar='S',
                        help="the run's length [s] (default: %(default)s)")
    parser.add_argument('--domain-id', type=int, default=229)
    args = parser.parse_args()
    if args.stop_at + args.stop + 4.0 > args.duration:
        parser.error('--duration must outlast the stop by 4 s at least')
    heard_again = 0
    print('try  heard again after [s]  exit  last line')
    for number in range(1, args.tries + 1):
        heard, status, last = one_try(args)
        heard_again += heard is not None
        shown = '-' if heard is None else f'{heard:.2f}'
        print(f'{number:3d}  {shown:>20}  {status:4d}  {last[:90]}', flush=True)
    print(f'heard the run again in {heard_again} of {args.tries} tries of a {args.stop:g} s '
          f'stop')


if __name__ == '__main__':
    main()
