"""What the 1 kHz loops share: process tuning and timing statistics (their pacing and
spinning: sus.nodes.pacing). No rclpy here."""

import ctypes
import gc
import os
import struct
import threading
from contextlib import contextmanager
from pathlib import Path

import numpy as np

PR_SET_TIMERSLACK = 29
CPU_DMA_LATENCY = '/dev/cpu_dma_latency'
DDS_SENDER = 'dds.asyn'


def tune_process(priority, children_ordinary=False):
    """Timer slack of 1 ns, and SCHED_FIFO at ``priority`` (1-99) if permitted.

    The calling thread (the loop) gets ``priority``; the threads the process started before
    are placed below it (``place_threads``). Returns True if the process runs SCHED_FIFO.
    Where the scheduler refuses (no CAP_SYS_NICE, a container), the process carries on as
    it was. ``children_ordinary``: the processes and threads it starts from now on do not
    inherit the priority (SCHED_RESET_ON_FORK).
    """
    try:
        ctypes.CDLL(None).prctl(PR_SET_TIMERSLACK, 1, 0, 0, 0)
    except (OSError, AttributeError):
        pass
    if priority <= 0:
        return False
    try:
        policy = os.SCHED_FIFO | (os.SCHED_RESET_ON_FORK if children_ordinary else 0)
        os.sched_setscheduler(0, policy, os.sched_param(priority))
    except (OSError, AttributeError):
        return False
    place_threads()
    return True


def place_threads():
    """Put this process's threads but the calling one one priority below it (nothing
    unless it runs SCHED_FIFO): DDS's reception and events, so that they deliver the loop's
    messages in time without preempting it; DDS's sender of resends (Fast DDS's
    ``dds.asyn``) too, but round-robin (SCHED_RR).

    The sender spins on a writer's lock while another thread holds it (ros2/rmw_fastrtps#666):
    at FIFO it keeps a holder of its priority waiting behind it for as long as it spins.
    Seen once, a sender of the plant's and one of the controller's spun at 90 % of a core
    each for 16 min, and nothing below the loops ran. Round-robin, it yields its CPU to the
    holder after its time slice (/proc/sys/kernel/sched_rr_timeslice_ms, 100 ms), and the
    spin ends. Not lower: a sender below the other DDS threads, holding the lock of a writer
    the loop publishes on while they preempt it, stalled the loop (a recorder's resends
    beside a second run: 3 runs of 6 with 200-300 missed steps and a 51-55 ms stall,
    against 1 of 6 at its priority).
    """
    policy = os.sched_getscheduler(0)
    priority = os.sched_getparam(0).sched_priority
    if policy & ~os.SCHED_RESET_ON_FORK != os.SCHED_FIFO:
        return
    below = os.sched_param(max(1, priority - 1))
    sender = os.SCHED_RR | (policy & os.SCHED_RESET_ON_FORK)
    for thread, name in other_threads():
        try:
            os.sched_setscheduler(thread, sender if name.startswith(DDS_SENDER) else policy,
                                  below)
        except OSError:
            pass   # it ended meanwhile


@contextmanager
def at_ordinary_priority():
    """Run the block with the calling thread at ordinary priority, then put it back: work
    that takes a core for long (a law's kernel loaded, hundreds of ms) must not keep the
    loops of other processes off it. A controller configured at SCHED_FIFO as it started
    beside a running plant stalled the plant's loop 100 ms, twice."""
    policy = os.sched_getscheduler(0)
    param = os.sched_getparam(0)
    lowered = policy & ~os.SCHED_RESET_ON_FORK in (os.SCHED_FIFO, os.SCHED_RR)
    if lowered:
        os.sched_setscheduler(0, os.SCHED_OTHER | (policy & os.SCHED_RESET_ON_FORK),
                              os.sched_param(0))
    try:
        yield
    finally:
        if lowered:
            os.sched_setscheduler(0, policy, param)


def other_threads():
    """[(kernel thread id, name)] of this process's threads but the calling one (Linux;
    else none)."""
    try:
        tasks = os.listdir('/proc/self/task')
    except OSError:
        return []
    me = threading.get_native_id()
    found = []
    for task in map(int, tasks):
        if task == me:
            continue
        try:
            found.append((task, Path(f'/proc/self/task/{task}/comm').read_text().strip()))
        except OSError:
            pass   # it ended meanwhile
    return found


def keep_cpus_awake():
    """Ask the kernel to keep every CPU out of its deeper idle states (a PM QoS request of
    0 us on CPU_DMA_LATENCY) for as long as the file descriptor returned stays open; None
    where refused (it needs root), the CPUs left as they were.

    A CPU woken from idle to serve a deadline is late by its exit latency. On the 2-core VM
    (cpuidle haltpoll), held at 0 us: lateness p99 9 us against 91, p99.9 75 against 676,
    missed steps 1 against 21 of 30 000 (benchmarks/realtime.py --duration 30, one run
    each). An idle CPU then polls: the host sees it busy.
    """
    try:
        fd = os.open(CPU_DMA_LATENCY, os.O_WRONLY)
    except OSError:
        return None
    try:
        os.write(fd, struct.pack('i', 0))
    except OSError:
        os.close(fd)
        return None
    return fd


def freeze_heap():
    """Move everything allocated at start-up out of the collector's sight."""
    gc.collect()
    gc.freeze()


class Histogram:
    """Durations counted in 1 us bins up to ``limit_us`` (the last bin takes the rest).

    Gives percentiles to 1 us without keeping samples, so adding allocates nothing.
    """

    def __init__(self, limit_us=20_000):
        self.counts = np.zeros(limit_us + 1, dtype=np.int64)
        self.limit = limit_us
        self.n = 0
        self.max_ns = 0

    def clear(self):
        self.counts[:self._top() + 1] = 0   # no sample lies above the maximum's bin
        self.n = 0
        self.max_ns = 0

    def add(self, duration_ns):
        bin_ = duration_ns // 1000
        self.counts[bin_ if 0 <= bin_ < self.limit else (0 if bin_ < 0 else self.limit)] += 1
        self.n += 1
        if duration_ns > self.max_ns:
            self.max_ns = duration_ns

    def summary(self, *percents):
        """The ``percents`` percentiles and the maximum [us]. A percentile is the upper edge
        of the bin holding it, at most the maximum; nan if there is no sample.

        Reads the bins up to the maximum's only: a window's summary costs tens of
        microseconds, inside the loop's idle time.
        """
        maximum = self.max_ns / 1000.0
        if self.n == 0:
            return [float('nan')] * len(percents) + [maximum]
        cumulative = np.cumsum(self.counts[:self._top() + 1])
        ranks = np.searchsorted(cumulative, np.array(percents) / 100.0 * self.n)
        return [min(float(rank) + 1.0, maximum) for rank in ranks] + [maximum]

    def _top(self):
        return min(self.max_ns // 1000, self.limit)
