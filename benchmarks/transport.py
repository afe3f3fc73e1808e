"""What a publish costs over Fast DDS per transport configuration, measured.

For each configuration a publisher process sends a sensor_msgs/JointState of 8 corners (3
arrays of 8 doubles, as the plant's states) at 1 kHz on absolute deadlines for --duration
seconds to a subscriber process, both SCHED_FIFO where permitted (sus.nodes.realtime, at
the plant's and controller's priority). It prints, per configuration: the cost of
publish() (timed around the call), the delivery latency (the send time on CLOCK_MONOTONIC
carried in the header stamp, against the receive time in the subscriber's callback), the
messages lost, the CPU of each process (user + system from /proc, share of one core), and
what shows the configuration took effect: the UDP datagrams the host sent per message
(/proc/net/snmp: about 0 when the data goes through shared memory) and the Fast DDS
threads of the publisher (dds.shm.* for the SHM transport, dds.udp.* for UDP, dds.asyn.*
for asynchronous publication). The reader keeps last 1, as the plant's and controllers'
readers do: a message replaced before its callback took it counts as lost. The publisher
spins the last 200 us before each deadline, as the plant does, which its CPU includes
(about 20 %). It prints figures and checks nothing.

    python benchmarks/transport.py [--duration S] [--domain-id N] [--only NAME ...]
"""

import argparse
import json
import os
import queue
import signal
import subprocess
import sys
import tempfile
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path

# Spun through before each deadline, so that the publish timed runs on an awake vCPU.
BUSY_WAIT_NS = 200_000

PERIOD_NS = 1_000_000
PRIORITY = 50            # the plant's and the controller's realtime_priority
TOPIC = 'transport_benchmark'
MATCH_TIMEOUT_S = 10.0
SETTLE_S = 1.0           # after matching, so that the reader has matched the writer too
TICKS_PER_S = os.sysconf('SC_CLK_TCK')

TRANSPORT_PROFILE = """<?xml version="1.0" encoding="UTF-8"?>
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <transport_descriptors>
      <transport_descriptor>
        <transport_id>only</transport_id>
        <type>{kind}</type>
      </transport_descriptor>
    </transport_descriptors>
    <participant profile_name="only_{kind}" is_default_profile="true">
      <rtps>
        <userTransports>
          <transport_id>only</transport_id>
        </userTransports>
        <useBuiltinTransports>false</useBuiltinTransports>
      </rtps>
    </participant>
  </profiles>
</dds>
"""


@dataclass
class Configuration:
    env: dict = field(default_factory=dict)   # what is added to both processes' environment
    reliability: str = 'reliable'
    depth: int = 5000                         # the writer's keep-last depth (a command's)
    serialized: bool = False                  # publish bytes serialized once, not the object
    subscribed: bool = True


def configurations(profiles):
    """{name: Configuration}; ``profiles`` is {kind: XML profile file} for SHM and UDPv4.

    Under ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST (what sus sets) rmw_fastrtps sets up the
    participant's transports itself (UDPv4 + SHM), whatever FASTDDS_BUILTIN_TRANSPORTS or a
    profile says: a transport is chosen under SUBNET, with discovery on this domain only.
    """
    profile = 'FASTRTPS_DEFAULT_PROFILES_FILE'   # what Fast DDS 2.14 reads
    subnet = {'ROS_AUTOMATIC_DISCOVERY_RANGE': 'SUBNET'}
    return {
        'no subscriber': Configuration(subscribed=False),
        'default (LOCALHOST)': Configuration(),
        'SUBNET': Configuration(env=subnet),
        'SUBNET, SHM only (env)': Configuration(env={**subnet,
                                                     'FASTDDS_BUILTIN_TRANSPORTS': 'SHM'}),
        'SUBNET, UDPv4 only (env)': Configuration(env={**subnet,
                                                       'FASTDDS_BUILTIN_TRANSPORTS': 'UDPv4'}),
        'SUBNET, SHM only (XML)': Configuration(env={**subnet, profile: profiles['SHM']}),
        'SUBNET, UDPv4 only (XML)': Configuration(env={**subnet, profile: profiles['UDPv4']}),
        'LOCALHOST, UDPv4 only (XML)': Configuration(env={profile: profiles['UDPv4']}),
        'asynchronous': Configuration(env={'RMW_FASTRTPS_PUBLICATION_MODE': 'ASYNCHRONOUS'}),
        'best effort': Configuration(reliability='best_effort'),
        'keep last 1': Configuration(depth=1),
        'serialized': Configuration(serialized=True),
    }


# -- the two processes ---------------------------------------------------------------------

def qos(reliability, depth):
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=depth,
                      reliability=ReliabilityPolicy[reliability.upper()],
                      durability=DurabilityPolicy.VOLATILE)


def fast_dds_threads():
    """{thread name with its numbers cut: count} of this process's Fast DDS threads."""
    names = {}
    for task in os.listdir('/proc/self/task'):
        with open(f'/proc/self/task/{task}/comm') as comm:
            name = comm.read().strip()
        if name.startswith('dds.'):
            kind = '.'.join(name.split('.')[:2])
            names[kind] = names.get(kind, 0) + 1
    return names


def shared_memory_segments():
    """How many Fast DDS shared-memory files this process has mapped."""
    with open('/proc/self/maps') as maps:
        return len({line.split()[-1] for line in maps if '/dev/shm/fastrtps_' in line})


def wait_until(deadline_ns):
    """Sleep until BUSY_WAIT_NS before ``deadline_ns``, then spin: a vCPU woken from idle
    runs slowly at first, which would be counted as the cost of the publish after it."""
    remaining = deadline_ns - BUSY_WAIT_NS - time.monotonic_ns()
    if remaining > 0:
        time.sleep(remaining * 1e-9)
    while time.monotonic_ns() < deadline_ns:
        pass


def publisher(args):
    import rclpy
    from sensor_msgs.msg import JointState

    from sus.cdr import joint_state_frame
    from sus.nodes.realtime import Histogram, tune_process
    from sus.nodes.stopping import note_signals, running
    from sus.topics import CORNER_NAMES, set_stamp

    rclpy.init()
    note_signals()   # SIGINT from the benchmark ends the loop, not a teardown half done
    node = rclpy.create_node('transport_publisher')
    writer = node.create_publisher(JointState, TOPIC, qos(args.reliability, args.depth))
    zeros = [0.0] * len(CORNER_NAMES)
    message = JointState(name=CORNER_NAMES, position=zeros, velocity=zeros, effort=zeros)
    frame = joint_state_frame(CORNER_NAMES)   # the same message as CDR bytes, as the plant's
    fifo = tune_process(PRIORITY)
    end = time.monotonic() + MATCH_TIMEOUT_S
    while args.subscribed and writer.get_subscription_count() < 1 and time.monotonic() < end:
        time.sleep(0.01)
    # Warm-up messages, stamped 0 and not counted, until the reader surely matched too.
    for _ in range(int(SETTLE_S * 100)):
        writer.publish(message)
        time.sleep(0.01)
    cost = Histogram()
    n = int(args.duration * 1000)
    print('START', flush=True)
    start = time.monotonic_ns() + PERIOD_NS
    for k in range(n):
        if not running():
            break
        deadline = start + k * PERIOD_NS
        wait_until(deadline)
        sent = time.monotonic_ns()
        if args.serialized:
            frame.set_stamp(sent)
            payload = frame.data()
            before = time.monotonic_ns()
            writer.publish(payload)
        else:
            set_stamp(message.header.stamp, sent)
            before = time.monotonic_ns()
            writer.publish(message)
        cost.add(time.monotonic_ns() - before)
    p50, p99, _ = cost.summary(50, 99)
    print('RESULT ' + json.dumps({
        'published': n, 'publish_p50_us': p50, 'publish_p99_us': p99, 'fifo': fifo,
        'threads': fast_dds_threads(), 'shm_segments': shared_memory_segments()}), flush=True)
    node.destroy_node()
    rclpy.try_shutdown()


def subscriber(args):
    import rclpy
    from rclpy.experimental import EventsExecutor
    from sensor_msgs.msg import JointState

    from sus.nodes.realtime import Histogram, tune_process
    from sus.nodes.stopping import note_signals, running
    from sus.topics import stamp_to_ns

    rclpy.init()
    note_signals()   # SIGINT from the benchmark: report and end
    node = rclpy.create_node('transport_subscriber')
    latency = Histogram()

    def on_state(message):
        sent = stamp_to_ns(message.header.stamp)
        if sent:   # not a warm-up message
            latency.add(time.monotonic_ns() - sent)

    node.create_subscription(JointState, TOPIC, on_state, qos(args.reliability, 1))
    executor = EventsExecutor()
    executor.add_node(node)
    fifo = tune_process(PRIORITY)
    while running():
        executor.spin_once(timeout_sec=0.1)
    p50, p99, _ = latency.summary(50, 99)
    print('RESULT ' + json.dumps({'received': latency.n, 'latency_p50_us': p50,
                                  'latency_p99_us': p99, 'fifo': fifo}), flush=True)
    executor.shutdown(timeout_sec=1.0)
    node.destroy_node()
    rclpy.try_shutdown()


# -- the benchmark -------------------------------------------------------------------------

def cpu_seconds(pid):
    """User + system CPU time of process ``pid`` [s] (Linux /proc)."""
    with open(f'/proc/{pid}/stat') as stat:
        fields = stat.read().rpartition(')')[2].split()
    return (int(fields[11]) + int(fields[12])) / TICKS_PER_S


def udp_datagrams_sent():
    """UDP datagrams this host (network namespace) has sent, IPv4."""
    with open('/proc/net/snmp') as snmp:
        header, values = [line.split() for line in snmp if line.startswith('Udp:')][:2]
    return int(values[header.index('OutDatagrams')])


class Child:
    """A benchmark process of its own session, its stdout read line by line."""

    def __init__(self, role, configuration, duration_s, env):
        command = [sys.executable, __file__, '--role', role, '--duration', str(duration_s),
                   '--reliability', configuration.reliability,
                   '--depth', str(configuration.depth)]
        if configuration.serialized:
            command.append('--serialized')
        if not configuration.subscribed:
            command.append('--unsubscribed')
        self.process = subprocess.Popen(command, env=env, stdout=subprocess.PIPE, text=True,
                                        start_new_session=True)
        self.lines = queue.Queue()
        threading.Thread(target=self._read, daemon=True).start()

    def _read(self):
        for line in self.process.stdout:
            self.lines.put(line.strip())

    def expect(self, prefix, timeout_s):
        """The rest of the first line starting with ``prefix``; None if none in time."""
        end = time.monotonic() + timeout_s
        while (remaining := end - time.monotonic()) > 0:
            try:
                line = self.lines.get(timeout=remaining)
            except queue.Empty:
                break
            if line.startswith(prefix):
                return line[len(prefix):]
        return None

    def stop(self):
        """SIGINT, then SIGKILL by PID if it has not ended within 5 s."""
        if self.process.poll() is None:
            self.process.send_signal(signal.SIGINT)
        try:
            self.process.wait(5.0)
        except subprocess.TimeoutExpired:
            self.process.kill()
            self.process.wait()


def measure(configuration, duration_s, domain_id):
    """The figures of one run of ``configuration``, as a dict."""
    env = {**os.environ, 'ROS_DOMAIN_ID': str(domain_id), 'PYTHONUNBUFFERED': '1',
           **configuration.env}
    env.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    children = {'publisher': Child('publisher', configuration, duration_s, env)}
    if configuration.subscribed:
        children['subscriber'] = Child('subscriber', configuration, duration_s, env)
    try:
        if children['publisher'].expect('START', MATCH_TIMEOUT_S + 30.0) is None:
            return {'error': 'the publisher did not start'}
        cpu = {name: cpu_seconds(c.process.pid) for name, c in children.items()}
        udp, started = udp_datagrams_sent(), time.monotonic()
        result = children['publisher'].expect('RESULT ', duration_s + 30.0)
        elapsed = time.monotonic() - started
        udp = udp_datagrams_sent() - udp
        cpu = {name: (cpu_seconds(c.process.pid) - cpu[name]) / elapsed
               for name, c in children.items()}
        if result is None:
            return {'error': 'the publisher did not finish'}
        figures = {**json.loads(result), 'cpu': cpu}
        figures['udp_per_message'] = udp / figures['published']
        if configuration.subscribed:
            time.sleep(0.5)   # the last messages on their way
            children['subscriber'].stop()
            received = children['subscriber'].expect('RESULT ', 5.0)
            if received is None:
                return {**figures, 'error': 'the subscriber did not report'}
            received = json.loads(received)
            figures.update(received, lost=figures['published'] - received['received'],
                           fifo=figures['fifo'] and received['fifo'])
        return figures
    finally:
        for child in children.values():
            child.stop()


def row(name, figures):
    if 'error' in figures:
        return f'| {name} | {figures["error"]} |'
    cpu = figures['cpu']
    threads = ', '.join(f'{kind} {count}' for kind, count in sorted(figures['threads'].items()))
    total = sum(cpu.values())
    return (f'| {name} | {figures["publish_p50_us"]:.0f} / {figures["publish_p99_us"]:.0f} | '
            + (f'{figures["latency_p50_us"]:.0f} / {figures["latency_p99_us"]:.0f} | '
               f'{figures["lost"]} | ' if 'lost' in figures else '- | - | ')
            + f'{100 * cpu["publisher"]:.0f} | {100 * cpu.get("subscriber", 0):.0f} | '
            f'{100 * total:.0f} | {"yes" if figures["fifo"] else "no"} | '
            f'{figures["udp_per_message"]:.2f} | {figures["shm_segments"]} | {threads} |')


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--duration', type=float, default=5.0, help='seconds per run')
    parser.add_argument('--domain-id', type=int, default=60)
    parser.add_argument('--only', nargs='+', metavar='NAME', help='these configurations')
    parser.add_argument('--role', choices=('publisher', 'subscriber'), help=argparse.SUPPRESS)
    parser.add_argument('--reliability', default='reliable', help=argparse.SUPPRESS)
    parser.add_argument('--depth', type=int, default=5000, help=argparse.SUPPRESS)
    parser.add_argument('--serialized', action='store_true', help=argparse.SUPPRESS)
    parser.add_argument('--unsubscribed', dest='subscribed', action='store_false',
                        help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.role == 'publisher':
        return publisher(args)
    if args.role == 'subscriber':
        return subscriber(args)
    with tempfile.TemporaryDirectory() as folder:
        profiles = {}
        for kind in ('SHM', 'UDPv4'):
            profiles[kind] = str(Path(folder) / f'only_{kind}.xml')
            Path(profiles[kind]).write_text(TRANSPORT_PROFILE.format(kind=kind))
        chosen = configurations(profiles)
        names = args.only or list(chosen)
        print(f'{args.duration:g} s at 1 kHz per configuration; times in us, CPU in % of '
              'one core')
        print('| configuration | publish p50 / p99 | latency p50 / p99 | lost | CPU pub | '
              'CPU sub | CPU total | FIFO | UDP datagrams / msg | SHM files (pub) | '
              'Fast DDS threads (pub) |')
        print('|' + ' --- |' * 11)
        for name in names:
            print(row(name, measure(chosen[name], args.duration, args.domain_id)), flush=True)


if __name__ == '__main__':
    sys.exit(main())
