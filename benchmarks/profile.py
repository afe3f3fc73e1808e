"""Where the CPU of road + plant + continuous skyhook goes in a real-time run.

Starts the three nodes as separate processes (the plant in real time), waits until the plant
runs, then for --duration seconds takes each thread's CPU from /proc (no profiler attached),
and for --duration seconds more samples each node with ``py-spy record --native`` (the
Python threads, with their C frames, waiting included; py-spy must be installed, and may
need root). Prints
per node its CPU by thread kind (the loop thread, DDS threads, others) and its functions
with the most samples, by self and by total; stops everything by PID.

    python benchmarks/profile.py [--duration S] [--top N] [--domain-id N]
"""

import argparse
import collections
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from sus.processes import stop

NODES = ('road', 'controller', 'plant')
NODE_ARGS = {
    'road': ['-p', 'profile:=pitch_mode'],
    'controller': ['-p', 'law:=continuous_skyhook'],
    'plant': ['-p', 'mode:=realtime'],
}
TICKS_PER_S = os.sysconf('SC_CLK_TCK')
SAMPLES_PER_S = 97   # not a divisor of the loops' 1 kHz, so samples fall on every phase
START_PATIENCE_S = 30.0
SPY_PRIORITY = 60   # above the nodes' loops (realtime_priority 50)


def start(env, log_dir):
    """The node processes, each logging to a file in ``log_dir``."""
    processes = {}
    for node in NODES:
        with open(os.path.join(log_dir, f'{node}.log'), 'w') as log:
            processes[node] = subprocess.Popen(
                [sys.executable, '-m', f'sus.nodes.{node}', '--ros-args', *NODE_ARGS[node]],
                env=env, stdout=log, stderr=subprocess.STDOUT, start_new_session=True)
    return processes


def wait_until_running(processes, log_dir):
    """Wait for the plant's 'running in realtime mode' line; False if it did not come."""
    end = time.monotonic() + START_PATIENCE_S
    log = os.path.join(log_dir, 'plant.log')
    while time.monotonic() < end and all(p.poll() is None for p in processes.values()):
        with open(log) as lines:
            if 'running in realtime mode' in lines.read():
                return True
        time.sleep(0.2)
    return False


def thread_kind(pid, tid, name):
    if tid == pid:
        return 'loop'
    return 'dds' if name.startswith('dds.') else 'other'


def thread_cpu(pid):
    """{(kind, thread name): [user, system] CPU seconds} of process ``pid``'s threads."""
    cpu = collections.defaultdict(lambda: [0.0, 0.0])
    for task in os.listdir(f'/proc/{pid}/task'):
        try:
            with open(f'/proc/{pid}/task/{task}/stat') as stat:
                text = stat.read()
        except OSError:
            continue   # the thread ended
        name = text[text.index('(') + 1:text.rindex(')')]
        fields = text.rpartition(')')[2].split()
        times = cpu[thread_kind(pid, int(task), name), name]
        times[0] += int(fields[11]) / TICKS_PER_S
        times[1] += int(fields[12]) / TICKS_PER_S
    return cpu


def cpu_shares(processes, duration_s):
    """{node: {(kind, name): (user, system) share of one core}} over ``duration_s``."""
    before = {node: thread_cpu(p.pid) for node, p in processes.items()}
    started = time.monotonic()
    time.sleep(duration_s)
    after = {node: thread_cpu(p.pid) for node, p in processes.items()}
    elapsed = time.monotonic() - started
    return {node: {key: tuple((end - begin) / elapsed for begin, end in
                              zip(before[node].get(key, (0.0, 0.0)), times, strict=True))
                   for key, times in after[node].items()}
            for node in processes}


def py_spy():
    """The py-spy installed beside this interpreter (a venv not activated), else on PATH."""
    beside = Path(sys.executable).parent / 'py-spy'
    return str(beside) if beside.is_file() else shutil.which('py-spy') or 'py-spy'


def record(processes, duration_s, out_dir):
    """py-spy on every node at once; {node: collapsed-stacks file}.

    py-spy runs SCHED_FIFO above the loops where permitted: at ordinary priority it got the
    CPU only while they slept, and saw them asleep 99 % of the time while they used 35 %.
    """
    try:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(SPY_PRIORITY))   # inherited
    except OSError:
        print('profile: py-spy runs at ordinary priority: its samples lean to idle moments')
    files = {node: os.path.join(out_dir, f'{node}.txt') for node in processes}
    spies = [subprocess.Popen([py_spy(), 'record', '--native', '--idle', '--pid',
                               str(p.pid), '--duration', str(round(duration_s)),
                               '--rate', str(SAMPLES_PER_S), '--format', 'raw', '--output',
                               files[node]], stdout=subprocess.DEVNULL,
                              stderr=subprocess.DEVNULL)
             for node, p in processes.items()]
    for spy in spies:
        spy.wait()
    return files


def top_functions(path):
    """(samples, Counter of self samples, Counter of total samples) by function."""
    self_samples, total_samples, samples = collections.Counter(), collections.Counter(), 0
    if not os.path.exists(path):
        return 0, self_samples, total_samples
    with open(path) as stacks:
        for line in stacks:
            stack, _, count = line.rstrip().rpartition(' ')
            frames = [frame.partition(' (')[0] for frame in stack.split(';')]
            count = int(count)
            samples += count
            self_samples[frames[-1]] += count
            for function in set(frames):
                total_samples[function] += count
    return samples, self_samples, total_samples


def print_node(node, shares, stacks, duration_s, top):
    kinds = collections.defaultdict(lambda: [0.0, 0.0])
    for (kind, _), (user, system) in shares.items():
        kinds[kind][0] += user
        kinds[kind][1] += system
    user = sum(u for u, _ in kinds.values())
    system = sum(s for _, s in kinds.values())
    print(f'{node}: {100 * (user + system):.0f} % of a core ({100 * user:.0f} user, '
          f'{100 * system:.0f} system)')
    for kind in ('loop', 'dds', 'other'):
        u, s = kinds.get(kind, (0.0, 0.0))
        names = sorted({name for (k, name), (a, b) in shares.items() if k == kind and a + b})
        print(f'  {kind:5} {100 * (u + s):5.1f} % ({100 * u:.1f} user, {100 * s:.1f} system)'
              f'{": " + ", ".join(names) if names and kind != "loop" else ""}')
    samples, self_samples, total_samples = top_functions(stacks)
    possible = SAMPLES_PER_S * duration_s
    print(f'  py-spy: {samples} samples ({possible:.0f} per Python thread)')
    # What every sample holds (the frames down to the loop) says nothing: left out.
    below_loop = collections.Counter({function: count for function, count in
                                      total_samples.items() if count < 0.99 * samples})
    for title, counter in (('self', self_samples), ('total', below_loop)):
        print(f'  top by {title}:')
        for function, count in counter.most_common(top):
            print(f'    {100 * count / max(samples, 1):5.1f} %  {function}')


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--duration', type=float, default=15.0, metavar='S',
                        help='length of each window, CPU then py-spy [s] (default: '
                             '%(default)s)')
    parser.add_argument('--top', type=int, default=12, metavar='N',
                        help='functions listed per node and order (default: %(default)s)')
    parser.add_argument('--stacks', metavar='DIR',
                        help='keep the collapsed stacks (<node>.txt, flamegraph.pl reads '
                             'them) and logs in DIR')
    parser.add_argument('--domain-id', type=int, default=231, metavar='N')
    args = parser.parse_args()
    env = dict(os.environ, ROS_DOMAIN_ID=str(args.domain_id), PYTHONUNBUFFERED='1')
    env.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    with tempfile.TemporaryDirectory(prefix='sus-profile-') as scratch:
        out_dir = args.stacks or scratch
        os.makedirs(out_dir, exist_ok=True)
        processes = start(env, out_dir)
        try:
            if not wait_until_running(processes, out_dir):
                sys.exit('profile: the plant did not start (see its log)')
            shares = cpu_shares(processes, args.duration)
            stacks = record(processes, args.duration, out_dir)
            if any(p.poll() is not None for p in processes.values()):
                sys.exit('profile: a node ended during the run')
        finally:
            stop(processes)
        print(f'real time, {args.duration:g} s per window, {os.cpu_count()} CPUs')
        for node in NODES:
            print_node(node, shares[node], stacks[node], args.duration, args.top)


if __name__ == '__main__':
    main()
