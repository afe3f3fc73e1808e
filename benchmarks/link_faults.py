"""The closed loop over a faulty link: the plant (with the road) in one network namespace,
the controller in another, joined by sus.delay_line with each delay, jitter and loss asked.

For each link: a real-time run of --duration seconds; prints what the plant says at its
end: latency, commands in time, stale and late commands, fail-safe events and steps, and
what the delay line carried and dropped. Needs root, iproute2 and /dev/net/tun.

    python benchmarks/link_faults.py [--duration S] [--domain-id N]
        [--link 'DELAY_MS JITTER_MS LOSS' ...]
"""

import argparse
import os
import shutil
import subprocess
import sys
import tempfile

from sus.netns import Link, unavailable
from sus.nodes.plant_report import run_ended_values
from sus.processes import node_command, ros_environment, stop
from sus.topics import ControllerStatus, LoopStatus

# The levels: delay 0.2 / 0.5 / 1 ms with 0.1 ms of jitter, loss 0.1 / 1 / 5 %.
LINKS = ('0 0 0', '0.2 0.1 0', '0.5 0.1 0', '1 0.1 0', '0 0 0.001', '0 0 0.01', '0 0 0.05')
WATCHDOG_STEPS = 3   # the default (config/nodes.yaml)
END_PATIENCE_S = 120.0   # beyond the duration, for discovery and the end
COLUMNS = (LoopStatus.KEYS['latency_us'], LoopStatus.KEYS['commands_in_time_percent'],
           LoopStatus.KEYS['commands_stale'], LoopStatus.KEYS['missed_steps'],
           ControllerStatus.KEYS['fail_safe_events'], ControllerStatus.KEYS['fail_safe_steps'])


def cpu_ticks():
    """(steal, all) ticks of this machine's CPUs so far, from /proc/stat."""
    with open('/proc/stat') as stat:
        ticks = [int(field) for field in stat.readline().split()[1:]]
    return ticks[7], sum(ticks)


def run(link, duration_s, domain_id, log_dir):
    """One real-time run across ``link``; the plant's summary, {} if it did not end."""
    nodes = {
        'controller': ('controller', ['-p', 'law:=continuous_skyhook']),
        'plant': ('plant', ['-p', 'mode:=realtime', '-p', f'duration_s:={duration_s}',
                            '-p', f'watchdog_timeout_steps:={WATCHDOG_STEPS}']),
        'road': ('plant', ['-p', 'profile:=pitch_mode']),
    }
    processes, logs = {}, {}
    for name, (side, args) in nodes.items():
        env = {**ros_environment(domain_id), **link.environment(side)}
        logs[name] = open(os.path.join(log_dir, f'{name}.log'), 'w+')
        processes[name] = subprocess.Popen(
            [*link.prefix(side), *node_command(name, args)], env=env, stdout=logs[name],
            stderr=subprocess.STDOUT, start_new_session=True)
    ended = False
    try:
        processes['plant'].wait(timeout=duration_s + END_PATIENCE_S)
        ended = processes['plant'].returncode == 0
    except subprocess.TimeoutExpired:
        pass   # stopped below, its run cut short: no figures
    finally:
        stop(processes)
    logs['plant'].seek(0)
    output = logs['plant'].read()
    for log in logs.values():
        log.close()
    return run_ended_values(output) if ended else {}


def main():
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--duration', type=float, default=20.0, metavar='S')
    parser.add_argument('--domain-id', type=int, default=229, metavar='N')
    parser.add_argument('--link', action='append', metavar="'DELAY_MS JITTER_MS LOSS'",
                        help=f'a link to try (default: each of {", ".join(LINKS)})')
    args = parser.parse_args()
    reason = unavailable(delay_line=True)
    if reason:
        sys.exit(f'link_faults: {reason}')
    print(f'{args.duration:g} s real time per link, watchdog {WATCHDOG_STEPS} steps, '
          f'{os.cpu_count()} CPUs')
    print(' | '.join(('delay ms', 'jitter ms', 'loss', *COLUMNS, 'host steal', 'delay line')))
    for spec in args.link or LINKS:
        delay_ms, jitter_ms, loss = spec.split()
        link = Link(os.getpid() % 100_000, ['--delay-ms', delay_ms, '--jitter-ms', jitter_ms,
                                            '--loss', loss])
        start = cpu_ticks()
        log_dir = tempfile.mkdtemp(prefix='link_faults_')
        try:
            link.create()
            values = run(link, args.duration, args.domain_id, log_dir)
        finally:
            carried = link.delete()
        if values:
            shutil.rmtree(log_dir)
        else:
            carried += f'; the plant did not end well: its log is in {log_dir}'
        steal, ticks = (end - begin for end, begin in zip(cpu_ticks(), start, strict=True))
        print(' | '.join((delay_ms, jitter_ms, loss, *(values.get(key, '-') for key in COLUMNS),
                          f'{100 * steal / ticks:.1f} %',
                          '; '.join(carried.split('\n')).strip('; '))), flush=True)


if __name__ == '__main__':
    main()
