"""Real-time figures of road + plant + continuous skyhook as separate processes over DDS.

Runs the set in real time for --duration seconds (60 by default), then in lockstep, and
prints the plant's step lateness, missed steps, state-to-command latency, the share of
commands in time, the CPU of each process and the lockstep speed. It prints figures and
checks nothing: the machine's load decides them (run it on a quiet machine).

    python benchmarks/realtime.py [--duration S] [--domain-id N]
"""

import argparse
import os
import signal
import subprocess
import sys
import time

from sus.diagnostics import StatusWatcher
from sus.topics import DIAGNOSTICS_DEPTH, DIAGNOSTICS_TOPIC

GOALS = """goals: lateness p99 < 50 us, 0 missed steps, latency p99 < 600 us,
       >= 99.9 % commands in time, lockstep >= 4x real time"""
NODES = ('road', 'controller', 'plant')
TICKS_PER_S = os.sysconf('SC_CLK_TCK')


def cpu_seconds(pid):
    """User + system CPU time of process ``pid`` [s] (Linux /proc)."""
    with open(f'/proc/{pid}/stat') as stat:
        fields = stat.read().rpartition(')')[2].split()
    return (int(fields[11]) + int(fields[12])) / TICKS_PER_S


def start(mode, duration_s, env):
    node_args = {
        'road': ['-p', 'profile:=pitch_mode'],
        'controller': ['-p', 'law:=continuous_skyhook'],
        'plant': ['-p', f'mode:={mode}', '-p', f'duration_s:={duration_s}'],
    }
    return {node: subprocess.Popen([sys.executable, '-m', f'sus.nodes.{node}', '--ros-args',
                                    *node_args[node]], env=env, stdout=subprocess.DEVNULL,
                                   stderr=subprocess.DEVNULL, start_new_session=True)
            for node in NODES}


def stop(processes):
    for process in processes.values():
        if process.poll() is None:
            process.send_signal(signal.SIGINT)
    for process in processes.values():
        try:
            process.wait(10.0)
        except subprocess.TimeoutExpired:
            process.kill()
            process.wait()


def run(mode, duration_s, env, listener):
    """Run the set; (the plant's last LoopStatus, {node: CPU share of one core})."""
    processes = start(mode, duration_s, env)
    try:
        listener.reset()
        # CPU is measured from the first diagnostics (the run is under way) to the end.
        while listener.last is None and processes['plant'].poll() is None:
            listener.spin(0.1)
        first = listener.last
        started = time.monotonic()
        cpu_start = {node: cpu_seconds(p.pid) for node, p in processes.items()}
        cpu = None
        while processes['plant'].poll() is None:
            listener.spin(0.1)
            if listener.last is not first and all(p.poll() is None
                                                  for p in processes.values()):
                elapsed = time.monotonic() - started
                cpu = {node: (cpu_seconds(p.pid) - cpu_start[node]) / elapsed
                       for node, p in processes.items()}
        listener.spin(0.5)
        if processes['plant'].returncode != 0 or listener.last is None:
            sys.exit(f'benchmark: the {mode} run failed (plant status '
                     f'{processes["plant"].returncode})')
        return listener.last, cpu or {}
    finally:
        stop(processes)


class Listener:
    """Keeps the plant's latest loop status (``last``)."""

    def __init__(self, domain_id):
        import rclpy
        from diagnostic_msgs.msg import DiagnosticArray
        from rclpy.experimental import EventsExecutor

        self.context = rclpy.Context()
        rclpy.init(context=self.context, domain_id=domain_id)
        self.node = rclpy.create_node('benchmark', context=self.context)
        self.watcher = StatusWatcher()
        self.node.create_subscription(DiagnosticArray, DIAGNOSTICS_TOPIC,
                                      lambda message: self.watcher.feed(message),
                                      DIAGNOSTICS_DEPTH)
        self.executor = EventsExecutor(context=self.context)
        self.executor.add_node(self.node)

    def reset(self):
        """Forget the statuses of the run before."""
        self.watcher = StatusWatcher()

    @property
    def last(self):
        return self.watcher.loop

    def spin(self, duration_s):
        end = time.monotonic() + duration_s
        while (remaining := end - time.monotonic()) > 0:
            self.executor.spin_once(timeout_sec=remaining)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--duration', type=float, default=60.0, metavar='S',
                        help='real-time run length [s] (default: %(default)s)')
    parser.add_argument('--lockstep-duration', type=float, default=10.0, metavar='S',
                        help='simulated length of the lockstep run [s] (default: %(default)s)')
    parser.add_argument('--domain-id', type=int, default=230, metavar='N')
    args = parser.parse_args()
    env = dict(os.environ, ROS_DOMAIN_ID=str(args.domain_id), PYTHONUNBUFFERED='1')
    env.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    os.environ.update(env)
    listener = Listener(args.domain_id)

    print(f'real time: {args.duration:g} s of road + plant + continuous_skyhook, '
          f'{os.cpu_count()} CPUs')
    realtime, cpu = run('realtime', args.duration, env, listener)
    lateness = '/'.join(f'{v:.0f}' for v in realtime.lateness_us)
    p50, p99, latency_max = realtime.latency_us
    print(f'  plant step lateness p50/p99/p99.9/max: {lateness} us')
    print(f'  missed steps: {realtime.missed_steps} of {realtime.steps} '
          f'(overruns {realtime.overruns}, road samples late {realtime.road_samples_late})')
    print(f'  state -> command latency p50/p99: {p50:.0f}/{p99:.0f} us (max {latency_max:.0f})')
    print(f'  commands answering the previous state: {realtime.commands_in_time_percent:.3f} %')
    print(f'  run wall time: {realtime.wall_time_s:.3f} s for {realtime.sim_time_s:.3f} s')
    print('  CPU (share of one core): ' + ', '.join(f'{node} {100 * share:.0f} %'
                                                   for node, share in cpu.items()))

    lockstep, cpu = run('lockstep', args.lockstep_duration, env, listener)
    steps_per_s = lockstep.steps / lockstep.wall_time_s
    print(f'lockstep: {lockstep.steps} steps in {lockstep.wall_time_s:.3f} s = '
          f'{steps_per_s:.0f} steps/s = {steps_per_s / 1000:.2f}x real time '
          f'(timeouts {lockstep.command_timeouts})')
    print('  CPU (share of one core): ' + ', '.join(f'{node} {100 * share:.0f} %'
                                                   for node, share in cpu.items()))
    print(GOALS)


if __name__ == '__main__':
    main()
