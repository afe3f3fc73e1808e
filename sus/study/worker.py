"""The first thing a sweep's worker process does, before it imports the core (seconds of
numba and scipy): to end with the sweep that started it. Kept light for that."""

import ctypes
import os
import signal

#: prctl's option, as sus.with_parent uses it for node processes (which the core may not
#: import: docs/architecture.md).
PR_SET_PDEATHSIG = 1


def end_with_sweep(sweep_pid):
    """A worker's initializer: the kernel kills it as the sweep that started it ends
    (Linux's PR_SET_PDEATHSIG), so that a killed sweep leaves no worker running its chunk
    for nobody, nor multiprocessing's resource tracker, which ends once they have. SIGKILL,
    not sus.with_parent's SIGHUP: a worker has nothing to close (the sweep keeps the rows),
    and the workers of a sweep under nohup ignore SIGHUP."""
    try:
        ctypes.CDLL(None, use_errno=True).prctl(PR_SET_PDEATHSIG, signal.SIGKILL, 0, 0, 0)
    except (OSError, AttributeError):
        pass   # not Linux: a worker outlives a killed sweep, as it did
    if os.getppid() != sweep_pid:
        os._exit(1)   # the sweep ended as this worker started
