"""Where a node process starts (``python -m sus.nodes.<node>``, ``ros2 run sus <node>``):
before the node's imports (rclpy, numpy, numba: most of a second), so that a Ctrl-C during
them ends the process at once and without a word, as SIGTERM does, not with a
KeyboardInterrupt's traceback. From run_node on, SIGINT is noted (sus.nodes.stopping).
No rclpy here.
"""

import importlib
import signal
import sys


def run(module):
    """Exit with the status of ``module``'s ``main()``."""
    if signal.getsignal(signal.SIGINT) is signal.default_int_handler:   # not ignored
        signal.signal(signal.SIGINT, signal.SIG_DFL)
    sys.exit(importlib.import_module(module).main())


def plant():
    run('sus.nodes.plant')


def controller():
    run('sus.nodes.controller')


def road():
    run('sus.nodes.road')


def recorder():
    run('sus.nodes.recorder')
