"""Runs a command that ends with the process that started it.

    python -m sus.with_parent PID COMMAND [ARG ...]

The kernel sends this process SIGHUP when its parent ends (Linux's PR_SET_PDEATHSIG,
which outlives the exec of COMMAND): the hang-up a terminal's programs get when it closes,
which ends a program that does not handle it; if the parent, PID, is gone already, COMMAND
is not run. So a ``sus up`` or ``sus bench`` that is killed (SIGKILL, out of memory)
leaves no node set running on its domain, and its recorder closes the bag, as on a Ctrl-C.
The kernel sends the signal again as each thread of the parent ends (a killed rclpy
process has a dozen): sus's nodes note it once (sus.nodes.stopping). No rclpy here.
"""

import ctypes
import os
import signal
import sys

PR_SET_PDEATHSIG = 1


def end_with(parent_pid):
    """SIGHUP to this process when its parent ends; False if ``parent_pid`` is no longer
    its parent."""
    try:
        ctypes.CDLL(None, use_errno=True).prctl(PR_SET_PDEATHSIG, signal.SIGHUP, 0, 0, 0)
    except (OSError, AttributeError):
        pass   # not Linux: the command runs as it would without
    return os.getppid() == parent_pid


def main(argv=None):
    argv = sys.argv[1:] if argv is None else argv
    if len(argv) < 2 or not argv[0].isdigit():
        print('usage: python -m sus.with_parent PID COMMAND [ARG ...]', file=sys.stderr)
        return 2
    if not end_with(int(argv[0])):
        return 1   # started by a process that ended meanwhile
    # Under nohup SIGHUP is ignored, and an ignored signal stays so across exec.
    signal.signal(signal.SIGHUP, signal.SIG_DFL)
    try:
        os.execvp(argv[1], argv[1:])
    except OSError as error:
        print(f'sus.with_parent: cannot run {argv[1]}: {error.strerror}', file=sys.stderr)
        return 127   # as a shell says a command was not found


if __name__ == '__main__':
    sys.exit(main())
