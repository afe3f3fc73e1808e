"""What a controller killed mid-run costs the plant: its loop, second by second.

Runs road + plant + continuous skyhook in real time (as benchmarks/realtime.py does),
SIGKILLs the controller --kill-at seconds of simulated time into the run, and prints, for
each second of the plant's /diagnostics, the steps it missed and its lateness p99, then how
many steps it missed after the kill and when it was last behind. Until Fast DDS forgets the
dead process (the lease of config/fastdds.xml), every message to its readers costs the
plant a failed try at the process's shared-memory port. It prints figures and checks
nothing: the machine's load decides them.

    python benchmarks/kill.py [--duration S] [--kill-at S] [--domain-id N]
"""

import argparse
import os
import signal

from realtime import Listener, start

from sus.processes import ros_environment, stop


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--duration', type=float, default=20.0, metavar='S',
                        help='real-time run length [s] (default: %(default)s)')
    parser.add_argument('--kill-at', type=float, default=8.0, metavar='S',
                        help='simulated time of the SIGKILL [s] (default: %(default)s)')
    parser.add_argument('--domain-id', type=int, default=229)
    args = parser.parse_args()
    if not 0 < args.kill_at < args.duration:
        parser.error('--kill-at must fall inside the run')
    env = ros_environment(args.domain_id)
    os.environ.update(env)   # the listener in this process discovers as the nodes do
    listener = Listener(args.domain_id)
    processes = start('realtime', args.duration, env)
    killed_at = None   # simulated time of the status the kill followed
    missed = 0
    behind = []   # (simulated time, steps missed in its second) after the kill
    try:
        print('sim time [s]  missed steps  lateness p99 [us]')
        seen = None
        while processes['plant'].poll() is None:
            listener.spin(0.05)
            status = listener.last
            if status is None or status is seen:
                continue
            seen = status
            window_missed, missed = status.missed_steps - missed, status.missed_steps
            print(f'{status.sim_time_s:12.1f}  {window_missed:12d}  '
                  f'{status.window_lateness_us[1]:17.0f}', flush=True)
            if killed_at is not None and window_missed:
                behind.append((status.sim_time_s, window_missed))
            if killed_at is None and status.sim_time_s >= args.kill_at:
                processes['controller'].send_signal(signal.SIGKILL)
                killed_at = status.sim_time_s
                print('controller killed', flush=True)
    finally:
        stop(processes)
    if killed_at is None:
        raise SystemExit('benchmark: the run ended before the kill')
    print(f'after the kill at {killed_at:.1f} s: {sum(n for _, n in behind)} missed steps; '
          + (f'the last in the second up to {behind[-1][0]:.1f} s' if behind
             else 'none'))


if __name__ == '__main__':
    main()
