"""A node's log for the thread of a 1 kHz loop.

rclpy's logger finds its caller with ``inspect.getframeinfo``, which reads the caller's
source file on every call, throttled or not: 370-390 us a line on the 2-core VM, a third
of a step. This one takes the caller's function, file and line from its frame alone and
hands the line to rcutils as rclpy does (the console, /rosout and the log file the same):
9 us a line.
"""

import sys
import time

from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from rclpy.logging import LoggingSeverity


class QuickLog:
    """``info``, ``warning`` and ``error`` of rclpy logger ``logger``, with rclpy's
    ``throttle_duration_sec`` (per call site, on the monotonic clock)."""

    def __init__(self, logger):
        self.name = logger.name
        self.logged_ns = {}   # (file, line) of a throttled call site: when it last logged

    def info(self, message, throttle_duration_sec=None):
        self._log(LoggingSeverity.INFO, message, throttle_duration_sec)

    def warning(self, message, throttle_duration_sec=None):
        self._log(LoggingSeverity.WARN, message, throttle_duration_sec)

    def error(self, message, throttle_duration_sec=None):
        self._log(LoggingSeverity.ERROR, message, throttle_duration_sec)

    def _log(self, severity, message, throttle_s):
        caller = sys._getframe(2)
        code = caller.f_code
        if throttle_s is not None:
            site, now = (code.co_filename, caller.f_lineno), time.monotonic_ns()
            if now - self.logged_ns.get(site, -sys.maxsize) < throttle_s * 1e9:
                return
            self.logged_ns[site] = now
        _rclpy.rclpy_logging_rcutils_log(severity, self.name, message, code.co_name,
                                         code.co_filename, caller.f_lineno)
