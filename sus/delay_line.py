"""A network link with delay, jitter and loss, where the kernel has no netem.

Two TUN devices are the link's ends: each IP packet one end's host sends is held for its
delay (``delay_s`` plus a uniform draw in +/- ``jitter_s``, so that packets overtake each
other when the jitter exceeds their spacing), or dropped with probability ``loss``, then
handed to the other end's host. Move each device into a network namespace of its own
(``ip link set DEV netns NS``; the file descriptor held here stays attached) and address
them point to point: the namespaces then talk through this process alone.

    python -m sus.delay_line END_A END_B [--delay-ms D] [--jitter-ms J] [--loss P]
                                         [--seed N] [--priority N]

Prints ``ready`` once both devices exist; on SIGTERM or SIGINT, what it forwarded and
dropped each way. Needs root (or CAP_NET_ADMIN) for /dev/net/tun.
"""

import argparse
import errno
import fcntl
import heapq
import os
import random
import select
import signal
import struct
import sys
import time

from sus.nodes.realtime import tune_process

TUNSETIFF = 0x400454CA
IFF_TUN, IFF_NO_PI = 0x0001, 0x1000
IFNAMSIZ = 16
MAX_PACKET = 65_535
STOP_CHECK_S = 0.1


def open_tun(name):
    """A file descriptor of the new TUN device ``name``: IP packets, no header."""
    if not 0 < len(name.encode()) < IFNAMSIZ or '/' in name or name.strip() != name:
        # The kernel would cut a longer name short, and the device be found by no one.
        raise ValueError(f'a device name has 1 to {IFNAMSIZ - 1} bytes, no "/" and no '
                         f'spaces, got {name!r}')
    fd = os.open('/dev/net/tun', os.O_RDWR | os.O_NONBLOCK)
    try:
        request = struct.pack(f'{IFNAMSIZ}sH22x', name.encode(), IFF_TUN | IFF_NO_PI)
        fcntl.ioctl(fd, TUNSETIFF, request)
    except OSError:
        os.close(fd)
        raise
    return fd


class DelayLine:
    """Packets held until their time, or dropped: the link's behaviour, with no devices.

    ``offer(packet, to, now)`` takes a packet for end ``to`` at ``now`` [s]; ``due(now)``
    gives the (end, packet) pairs whose time has come, in the order of their times.
    """

    def __init__(self, delay_s=0.0, jitter_s=0.0, loss=0.0, seed=0):
        if not (delay_s >= 0.0 and 0.0 <= jitter_s <= delay_s and 0.0 <= loss <= 1.0):
            raise ValueError(f'need delay >= jitter >= 0 and 0 <= loss <= 1, got delay '
                             f'{delay_s!r} s, jitter {jitter_s!r} s, loss {loss!r}')
        self.delay_s, self.jitter_s, self.loss = delay_s, jitter_s, loss
        self.random = random.Random(seed)
        self.held = []   # heap of (release time, sequence, end, packet)
        self.sequence = 0
        self.forwarded = [0, 0]   # by the end it went to
        self.dropped = [0, 0]

    def offer(self, packet, to, now):
        if self.loss and self.random.random() < self.loss:
            self.dropped[to] += 1
            return
        delay = self.delay_s + (self.random.uniform(-self.jitter_s, self.jitter_s)
                                if self.jitter_s else 0.0)
        heapq.heappush(self.held, (now + delay, self.sequence, to, packet))
        self.sequence += 1

    def next_due(self):
        """The time [s] of the next packet, None if none is held."""
        return self.held[0][0] if self.held else None

    def due(self, now):
        while self.held and self.held[0][0] <= now:
            _, _, to, packet = heapq.heappop(self.held)
            self.forwarded[to] += 1
            yield to, packet


def serve(fds, line, running):
    """Carry packets between the two devices ``fds`` through ``line`` while ``running()``
    and both devices exist (a device is gone with the namespace it was moved to)."""
    while running():
        next_due = line.next_due()
        # At most 0.1 s: a signal does not end the wait (PEP 475), running() is asked again.
        timeout = STOP_CHECK_S if next_due is None else \
            min(STOP_CHECK_S, max(0.0, next_due - time.monotonic()))
        readable, _, _ = select.select(fds, [], [], timeout)
        now = time.monotonic()
        for source in readable:
            while True:
                try:
                    packet = os.read(source, MAX_PACKET)
                except BlockingIOError:
                    break
                except OSError as error:
                    if error.errno == errno.EBADFD:   # the device was removed
                        return
                    raise
                line.offer(packet, 1 - fds.index(source), now)
        for to, packet in line.due(time.monotonic()):
            try:
                os.write(fds[to], packet)
            except OSError:
                line.dropped[to] += 1   # the device is down or its queue full


def main(argv=None):
    parser = argparse.ArgumentParser(prog='python -m sus.delay_line', description=__doc__.split(
        '\n\n')[0])
    parser.add_argument('ends', nargs=2, metavar='END', help='names of the two TUN devices')
    parser.add_argument('--delay-ms', type=float, default=0.0)
    parser.add_argument('--jitter-ms', type=float, default=0.0)
    parser.add_argument('--loss', type=float, default=0.0, help='share of packets dropped')
    parser.add_argument('--seed', type=int, default=0)
    parser.add_argument('--priority', type=int, default=60,
                        help='SCHED_FIFO priority where permitted: a link is not starved by '
                             'the nodes it carries (default 60, above their loops)')
    args = parser.parse_args(argv)
    try:
        line = DelayLine(args.delay_ms / 1e3, args.jitter_ms / 1e3, args.loss, args.seed)
        fds = [open_tun(name) for name in args.ends]
    except (ValueError, OSError) as error:
        print(f'sus.delay_line: {error}', file=sys.stderr)
        return 2
    stopping = []
    for number in (signal.SIGTERM, signal.SIGINT):
        signal.signal(number, lambda *_: stopping.append(True))
    tune_process(args.priority)
    print('ready', flush=True)
    serve(fds, line, lambda: not stopping)
    for to, name in enumerate(args.ends):
        print(f'to {name}: {line.forwarded[to]} forwarded, {line.dropped[to]} dropped')
    return 0


if __name__ == '__main__':
    sys.exit(main())
