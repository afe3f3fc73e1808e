"""Recorder throughput, CPU and message loss at the plant's full topic set at 1 kHz.

By default runs ``sus record`` and benchmarks/fake_plant.py (6 JointState topics at 1 kHz,
as in sus.bag.topics) as two processes on ROS_DOMAIN_ID 232, localhost only, then reads
the bag. With --nodes it runs the real node set instead, ``sus up --mode realtime
--record`` (road, plant, continuous skyhook, recorder: 10 topics, 9 of them at 1 kHz), and
checks the bag against what each node reports it published:

    python benchmarks/recording.py                          # fake plant, 60 s
    python benchmarks/recording.py --nodes                  # the node set, 60 s
    python benchmarks/recording.py --nodes --duration 600   # the 10-minute run

It prints figures and checks nothing: the machine's load decides them.
"""

import argparse
import os
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
TICKS_PER_S = os.sysconf('SC_CLK_TCK')
SAMPLE_S = 0.5
SETTLE_S = 10.0


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--duration', type=float, default=60.0, help='publishing time [s]')
    parser.add_argument('--rate', type=float, default=1000.0,
                        help='fake plant rate [Hz] (the node set runs at its own 1 kHz)')
    parser.add_argument('--nodes', action='store_true',
                        help='record the real node set in real time instead of the fake plant')
    parser.add_argument('--domain-id', type=int, default=176, metavar='N',
                        help='ROS_DOMAIN_ID of the --nodes run (default: %(default)s)')
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as folder:
        bag = Path(folder) / 'bench'
        if args.nodes:
            _nodes(bag, args.duration, args.domain_id)
        else:
            _fake_plant(bag, args.duration, args.rate)


def _nodes(bag, duration_s, domain_id):
    from sus.bag.published import compare
    from sus.bag.reader import Bag

    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST', PYTHONUNBUFFERED='1')
    # The nodes' output goes to a file: a pipe not read until the end would fill and block
    # them.
    log = open(bag.parent / 'up.log', 'w+')
    up = subprocess.Popen([sys.executable, '-m', 'sus.cli.main', 'up', '--mode', 'realtime',
                           '--road', 'pitch_mode', '--controller', 'continuous_skyhook',
                           '--duration', str(duration_s), '--domain-id', str(domain_id),
                           '--record', str(bag)], env=env,
                          stdout=log, stderr=subprocess.STDOUT)
    # CPU from SETTLE_S on (start-up and the handshake done) to each process's end.
    cpu = {}   # {pid: (name, first CPU [s], first time, last CPU [s], last time)}
    settled = time.monotonic() + SETTLE_S
    while up.poll() is None:
        now = time.monotonic()
        for pid, name in _children(up.pid).items():
            seconds = _cpu_seconds(pid)
            if seconds is not None:
                first = cpu.get(pid, (name, seconds, now))[:3] if now >= settled else \
                    (name, seconds, now)
                cpu[pid] = (*first, seconds, now)
        time.sleep(SAMPLE_S)
    log.seek(0)
    output = log.read()
    log.close()
    if up.returncode != 0:
        sys.exit(f'benchmark: sus up failed ({up.returncode}):\n{output}')
    # The nodes' own account of their end: counts, acknowledgements, stragglers.
    for line in output.splitlines():
        if any(word in line for word in ('published ', 'acknowledged', 'did not stop')):
            print(line)
    recorded = Bag(bag)
    counts = compare(recorded)
    span_ns, total = _span(recorded)
    payload = _message_bytes(output)
    size = sum(f.stat().st_size for f in bag.glob('*.mcap'))
    published = sum(c.published for c in counts)
    lost = sum(c.lost for c in counts)
    print(f'real time: {duration_s:g} s of road + plant + continuous_skyhook, recorded, '
          f'{os.cpu_count()} CPUs')
    print(f'{"topic":<22} {"published":>10} {"recorded":>10} {"lost":>6}')
    for c in counts:
        print(f'{c.topic:<22} {c.published:>10} {c.recorded:>10} {c.lost:>6}')
    print(f'recorded {sum(c.recorded for c in counts)} of the {published} messages the nodes '
          f'published, lost {lost} ({lost / max(published, 1):.4%})')
    span_s = span_ns / 1e9
    print(f'throughput {total / span_s:,.0f} messages/s, {payload / span_s / 1e6:.2f} MB/s of '
          f'messages, {size / span_s / 1e6:.2f} MB/s on disk ({size / 1e6:.1f} MB, zstd '
          f'chunks), over {span_s:.1f} s')
    loop = _plant_loop(recorded)
    if loop is not None:
        lateness = '/'.join(f'{v:.0f}' for v in loop.lateness_us)
        print(f'plant: {loop.steps} steps, missed {loop.missed_steps}, lateness '
              f'p50/p99/p99.9/max {lateness} us, commands in '
              f'time {loop.commands_in_time_percent:.3f} %')
    print(f'CPU (share of one core, from {SETTLE_S:g} s after the start to the end):')
    for name, first_s, first_t, last_s, last_t in sorted(cpu.values()):
        share = (last_s - first_s) / max(last_t - first_t, 1e-9)
        print(f'  {name:<12} {share:6.1%}  ({last_s:.1f} s CPU)')


def _children(pid):
    """{pid: node name} of the processes ``sus up`` (``pid``) started."""
    try:
        with open(f'/proc/{pid}/task/{pid}/children') as children:
            pids = [int(word) for word in children.read().split()]
    except OSError:
        return {}
    names = {}
    for child in pids:
        try:
            with open(f'/proc/{child}/cmdline', 'rb') as cmdline:
                words = cmdline.read().decode().split('\0')
        except OSError:
            continue
        module = words[words.index('-m') + 1] if '-m' in words else words[0]
        names[child] = 'recorder' if module == 'sus.cli.main' else module.rpartition('.')[2]
    return names


def _cpu_seconds(pid):
    """User + system CPU time of process ``pid`` [s], None once it has gone."""
    try:
        with open(f'/proc/{pid}/stat') as stat:
            fields = stat.read().rpartition(')')[2].split()
    except OSError:
        return None
    return (int(fields[11]) + int(fields[12])) / TICKS_PER_S


def _span(bag):
    """(time from the first message to the last [ns], messages) of ``bag``, from its
    metadata.yaml."""
    information = bag.information
    return (information['duration']['nanoseconds'],
            sum(entry['message_count'] for entry in information['topics_with_message_count']))


def _message_bytes(output):
    """Bytes of the recorded messages, from the MB column of the recorder's summary."""
    lines = output[output.index('topic '):].splitlines()[1:] if 'topic ' in output else []
    return sum(float(line.split()[4]) for line in lines
               if line.startswith('/') and len(line.split()) >= 7) * 1e6


def _plant_loop(bag):
    """The plant's last LoopStatus in ``bag``, None without one."""
    from sus.diagnostics import StatusWatcher
    from sus.topics import DIAGNOSTICS_TOPIC

    watcher = StatusWatcher()
    for _, message in bag.decoded([DIAGNOSTICS_TOPIC]):
        watcher.feed(message)
    return watcher.loop


def _fake_plant(bag, duration_s, rate_hz):
    env = dict(os.environ, ROS_DOMAIN_ID='232', ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST')
    steps = int(duration_s * rate_hz)
    recorder = subprocess.Popen([sys.executable, '-m', 'sus.cli.main', 'record', '-o',
                                 str(bag), *_topics()], env=env, stdout=subprocess.PIPE,
                                text=True)
    started = time.perf_counter()
    publisher = subprocess.run([sys.executable, str(HERE / 'fake_plant.py'), '--count',
                                str(steps), '--rate', str(rate_hz), '--wait', '10'],
                               env=env, capture_output=True, text=True, check=True)
    elapsed = time.perf_counter() - started
    recorder.send_signal(signal.SIGINT)
    _, status, usage = os.wait4(recorder.pid, 0)
    recorder.returncode = os.waitstatus_to_exitcode(status)
    print(recorder.stdout.read())
    _report(bag, steps, elapsed, usage, publisher.stdout.strip())


def _topics():
    sys.path.insert(0, str(HERE.parent))
    from sus.bag.topics import ALL_TOPICS

    return list(ALL_TOPICS)


def _report(bag, steps, elapsed, usage, published):
    from sus.bag.metadata import read

    information = read(bag)
    recorded = {t['topic_metadata']['name']: t['message_count']
                for t in information['topics_with_message_count']}
    total = sum(recorded.values())
    size = sum(f.stat().st_size for f in bag.glob('*.mcap'))
    cpu = usage.ru_utime + usage.ru_stime
    expected = steps * len(_topics())
    print(f'publisher: {published}')
    print(f'recorded {total} of {expected} messages, lost {expected - total} '
          f'({(expected - total) / expected:.3%})')
    for topic, count in sorted(recorded.items()):
        print(f'  {topic:<22} {count:>9} (lost {steps - count})')
    print(f'throughput {total / elapsed:,.0f} messages/s, {size / elapsed / 1e6:.2f} MB/s '
          f'on disk ({size / 1e6:.1f} MB, zstd chunks), over {elapsed:.1f} s')
    print(f'recorder CPU {cpu:.1f} s = {cpu / elapsed:.0%} of one core '
          f'(max RSS {usage.ru_maxrss / 1024:.0f} MB)')


if __name__ == '__main__':
    main()
