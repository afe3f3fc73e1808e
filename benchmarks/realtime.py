"""Real-time figures of road + plant + continuous skyhook as separate processes over DDS.

Runs the set in real time for --duration seconds (60 by default), then in lockstep, and
prints the plant's step lateness, missed steps, road samples late, state-to-command
latency, the share of commands in time, the CPU of each process and of each kind of its
threads (its loop, its DDS threads, the others), and the lockstep speed. It prints figures
and checks nothing: the machine's load decides them (run it on a quiet machine).

With --load N, N busy processes at ordinary priority run beside the real-time run, as the
rest of a loaded machine would: what they take and what the loops keep shows whether the
node set's priorities hold. With --standby N, N more controllers wait inactive (ready for
a swap, `initial_state:=inactive`), as a swap's next controller does: what they cost.

    python benchmarks/realtime.py [--duration S] [--load N] [--standby N] [--domain-id N]
"""

import argparse
import os
import subprocess
import sys
import time

from sus.diagnostics import StatusWatcher
from sus.processes import paced_priority, ros_environment, stop
from sus.topics import DIAGNOSTICS_DEPTH, DIAGNOSTICS_TOPIC

GOALS = """goals: lateness p99 < 50 us, 0 missed steps in 60 s, latency p99 < 400 us,
       >= 99.9 % commands in time, lockstep >= 5x real time,
       CPU of one core: plant <= 30 %, controller <= 10 %, road <= 5 %"""
TICKS_PER_S = os.sysconf('SC_CLK_TCK')
THREAD_KINDS = ('loop', 'DDS', 'other')
# Fast DDS names its threads dds.<what> (dds.ev.0, dds.udp.7001, dds.shm.wdog, ...).
DDS_THREAD_PREFIX = 'dds.'
# A busy process of --load ends by itself this long after the real-time run should have,
# should this script be killed before it stops them.
LOAD_MARGIN_S = 60.0


def cpu_seconds(pid):
    """User + system CPU time of process ``pid`` [s] (Linux /proc)."""
    with open(f'/proc/{pid}/stat') as stat:
        return _stat_cpu_seconds(stat.read())


def _stat_cpu_seconds(stat):
    fields = stat.rpartition(')')[2].split()
    return (int(fields[11]) + int(fields[12])) / TICKS_PER_S


def thread_kind(pid, tid, name):
    """'loop' for the main thread (the node's loop runs there), 'DDS' for Fast DDS's,
    'other' for the rest (rclpy's, numba's, ...)."""
    if tid == pid:
        return 'loop'
    return 'DDS' if name.startswith(DDS_THREAD_PREFIX) else 'other'


def thread_cpu_seconds(pid):
    """{tid: (kind, user + system CPU time [s])} of the threads of process ``pid``."""
    threads = {}
    for task in os.listdir(f'/proc/{pid}/task'):
        try:
            with open(f'/proc/{pid}/task/{task}/comm') as comm, \
                    open(f'/proc/{pid}/task/{task}/stat') as stat:
                name, seconds = comm.read().strip(), _stat_cpu_seconds(stat.read())
        except OSError:
            continue   # it ended meanwhile
        threads[int(task)] = (thread_kind(pid, int(task), name), seconds)
    return threads


def kind_shares(before, after, elapsed_s):
    """{kind: CPU share of one core} between two thread_cpu_seconds; a thread started in
    between counts from zero."""
    shares = dict.fromkeys(THREAD_KINDS, 0.0)
    for tid, (kind, seconds) in after.items():
        shares[kind] += (seconds - before.get(tid, (kind, 0.0))[1]) / elapsed_s
    return shares


def scheduling(tid):
    """How thread ``tid`` is scheduled: 'FIFO 50', 'other' (SCHED_OTHER and the rest), or
    '?' if it ended."""
    try:
        if os.sched_getscheduler(tid) == os.SCHED_FIFO:
            return f'FIFO {os.sched_getparam(tid).sched_priority}'
    except OSError:
        return '?'
    return 'other'


def start_load(n, duration_s):
    """``n`` busy processes at ordinary priority, each ending by itself after ``duration_s``."""
    busy = f'import time\nend = time.monotonic() + {duration_s!r}\n' \
           'while time.monotonic() < end:\n    pass\n'
    return [subprocess.Popen([sys.executable, '-c', busy], start_new_session=True)
            for _ in range(n)]


def stop_load(load):
    for process in load:
        process.kill()
        process.wait()


def start(mode, duration_s, env, standby=0):
    node_args = {
        'road': ('road', ['-p', 'profile:=pitch_mode', *paced_priority(mode)]),
        'controller': ('controller', ['-p', 'law:=continuous_skyhook', *paced_priority(mode)]),
        **{f'standby {i + 1}': ('controller', ['-p', 'law:=continuous_skyhook', '-p',
                                               'initial_state:=inactive', '-r',
                                               f'__node:=standby_{i + 1}'])
           for i in range(standby)},
        'plant': ('plant', ['-p', f'mode:={mode}', '-p', f'duration_s:={duration_s}']),
    }
    return {name: subprocess.Popen([sys.executable, '-m', f'sus.nodes.{node}', '--ros-args',
                                    *args], env=env, stdout=subprocess.DEVNULL,
                                   stderr=subprocess.DEVNULL, start_new_session=True)
            for name, (node, args) in node_args.items()}


def run(mode, duration_s, env, listener, load=(), standby=0):
    """Run the set beside the ``load`` processes; (the plant's last LoopStatus, {process:
    CPU share of one core}, {node: {thread kind: CPU share}}, {node: {thread kind: its
    threads' scheduling}})."""
    processes = start(mode, duration_s, env, standby)
    measured = {**processes, **{f'load {i + 1}': p for i, p in enumerate(load)}}
    try:
        listener.reset()
        # CPU is measured from the first diagnostics (the run is under way) to the end.
        while listener.last is None and processes['plant'].poll() is None:
            listener.spin(0.1)
        first = listener.last
        started = time.monotonic()
        try:
            cpu_start = {name: cpu_seconds(p.pid) for name, p in measured.items()}
            threads_start = {node: thread_cpu_seconds(p.pid) for node, p in processes.items()}
        except FileNotFoundError:   # a node has ended: the run is over
            sys.exit(f'benchmark: the {mode} run ended before its CPU could be measured: '
                     f'make it longer')
        policies = {node: kind_scheduling(threads) for node, threads in threads_start.items()}
        # A node's DDS threads end before it does: each thread's last reading is kept.
        threads_end = {node: dict(threads) for node, threads in threads_start.items()}
        cpu, threads = {}, {}
        while processes['plant'].poll() is None:
            listener.spin(0.1)
            if listener.last is not first and all(p.poll() is None
                                                  for p in measured.values()):
                elapsed = time.monotonic() - started
                try:
                    cpu = {name: (cpu_seconds(p.pid) - cpu_start[name]) / elapsed
                           for name, p in measured.items()}
                    for node, p in processes.items():
                        threads_end[node].update(thread_cpu_seconds(p.pid))
                except FileNotFoundError:
                    break   # a node ended meanwhile: the last readings stand
                threads = {node: kind_shares(threads_start[node], threads_end[node], elapsed)
                           for node in processes}
        listener.spin(0.5)
        processes['plant'].wait()
        for node, process in processes.items():
            if node != 'plant' and process.poll() is not None:
                sys.exit(f'benchmark: {node} exited with status {process.returncode} during '
                         f'the {mode} run')
        if processes['plant'].returncode != 0 or listener.last is None:
            sys.exit(f'benchmark: the {mode} run failed (plant status '
                     f'{processes["plant"].returncode})')
        if not cpu:
            sys.exit(f'benchmark: the {mode} run ended before its CPU could be measured: '
                     f'make it longer')
        return listener.last, cpu, threads, policies
    finally:
        stop(processes)


def kind_scheduling(threads):
    """{thread kind: how its threads are scheduled, 'FIFO 49', or 'FIFO 49/other' if mixed}
    of a thread_cpu_seconds."""
    found = {kind: set() for kind in THREAD_KINDS}
    for tid, (kind, _) in threads.items():
        found[kind].add(scheduling(tid))
    return {kind: '/'.join(sorted(policies)) for kind, policies in found.items()}


def print_cpu(cpu, threads, policies):
    print('  CPU (share of one core): ' + ', '.join(f'{name} {100 * share:.0f} %'
                                                   for name, share in cpu.items()))
    for node, shares in threads.items():
        print(f'    {node} threads: ' + ', '.join(
            f'{kind} {100 * share:.0f} % ({policies[node][kind]})'
            for kind, share in shares.items()))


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
                        help='simulated length of the lockstep run [s], 0 for none (default: '
                             '%(default)s)')
    parser.add_argument('--load', type=int, default=0, metavar='N',
                        help='busy processes at ordinary priority beside the real-time run '
                             '(default: %(default)s)')
    parser.add_argument('--standby', type=int, default=0, metavar='N',
                        help='inactive controllers beside the active one (default: '
                             '%(default)s)')
    parser.add_argument('--domain-id', type=int, default=230, metavar='N')
    args = parser.parse_args()
    # A plant's duration_s of 0 runs until it is stopped.
    if not args.duration > 0 or not args.lockstep_duration >= 0:
        parser.error('--duration must be above 0, --lockstep-duration 0 or above')
    env = ros_environment(args.domain_id)
    os.environ.update(env)   # the listener in this process discovers as the nodes do
    listener = Listener(args.domain_id)

    print(f'real time: {args.duration:g} s of road + plant + continuous_skyhook, '
          f'{args.standby} inactive controllers, {os.cpu_count()} CPUs, {args.load} busy '
          f'processes beside')
    load = start_load(args.load, args.duration + LOAD_MARGIN_S)
    try:
        realtime, cpu, threads, policies = run('realtime', args.duration, env, listener, load,
                                               args.standby)
    finally:
        stop_load(load)
    lateness = '/'.join(f'{v:.0f}' for v in realtime.lateness_us)
    p50, p99, latency_max = realtime.latency_us
    print(f'  plant step lateness p50/p99/p99.9/max: {lateness} us')
    print(f'  missed steps: {realtime.missed_steps} of {realtime.steps} '
          f'(overruns {realtime.overruns}, road samples late {realtime.road_samples_late})')
    print(f'  state -> command latency p50/p99: {p50:.0f}/{p99:.0f} us (max {latency_max:.0f})')
    print(f'  commands answering the previous state: {realtime.commands_in_time_percent:.3f} %')
    print(f'  run wall time: {realtime.wall_time_s:.3f} s for {realtime.sim_time_s:.3f} s')
    print_cpu(cpu, threads, policies)
    if args.lockstep_duration:
        print_lockstep(run('lockstep', args.lockstep_duration, env, listener))
    print(GOALS)


def print_lockstep(figures):
    """The lockstep run's line and CPU; ``figures`` as ``run`` gives them."""
    lockstep, cpu, threads, policies = figures
    steps_per_s = lockstep.steps / lockstep.wall_time_s
    print(f'lockstep: {lockstep.steps} steps in {lockstep.wall_time_s:.3f} s = '
          f'{steps_per_s:.0f} steps/s = {steps_per_s / 1000:.2f}x real time '
          f'(timeouts {lockstep.command_timeouts})')
    print_cpu(cpu, threads, policies)


if __name__ == '__main__':
    main()
