"""What the 1 kHz loops share: process tuning and timing statistics (their pacing and
spinning: sus.nodes.pacing). No rclpy here."""

import ctypes
import gc
import os
import threading

import numpy as np

PR_SET_TIMERSLACK = 29


def tune_process(priority, children_ordinary=False):
    """Timer slack of 1 ns, and SCHED_FIFO at ``priority`` (1-99) if permitted.

    The calling thread (the loop) gets ``priority``; the threads the process started before
    (DDS's reception and events, which rclpy starts with the node) one less, so that they
    deliver the loop's messages in time without preempting it. Returns True if the process
    runs SCHED_FIFO. Where the scheduler refuses (no CAP_SYS_NICE, a container), the process
    carries on as it was. ``children_ordinary``: the processes and threads it starts from
    now on do not inherit the priority (SCHED_RESET_ON_FORK).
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
    for thread in other_threads():
        try:
            os.sched_setscheduler(thread, policy, os.sched_param(max(1, priority - 1)))
        except OSError:
            pass   # it ended meanwhile
    return True


def other_threads():
    """Kernel thread ids of this process's threads but the calling one (Linux; else none)."""
    try:
        tasks = os.listdir('/proc/self/task')
    except OSError:
        return []
    me = threading.get_native_id()
    return [int(task) for task in tasks if int(task) != me]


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
