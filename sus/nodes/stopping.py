"""How a node ends on SIGINT, SIGTERM or SIGHUP: the signal is noted, and the node's loops,
which ask ``running()``, end at their next check.

SIGHUP says the process that started the node has gone (sus.with_parent; a terminal closed).
The kernel sends it again as each thread of a killed parent ends, so it is noted once: a
second signal, which cuts a recorder's drain short, is a SIGINT or SIGTERM.

Raising from the handler instead (KeyboardInterrupt) unwinds whatever runs at that moment,
a callback inside the executor's C++ dispatch or rclpy's message conversion included.
"""

import signal

_received = []


def _note(number, frame):
    if number != signal.SIGHUP or not parent_gone():
        _received.append(number)


def note_signals(forget=True):
    """From now on note SIGINT, SIGTERM and SIGHUP instead of acting on them, whatever
    their disposition was (ignored too, as a background job of a non-interactive shell
    inherits SIGINT), but a SIGHUP ignored (nohup); returns the handlers replaced, as
    ``{signal number: handler}``.
    Signals noted before are forgotten unless ``forget`` is false (``sus up``, whose
    signals are noted from its first moment, sus.cli.main)."""
    if forget:
        _received.clear()
    numbers = [signal.SIGINT, signal.SIGTERM]
    # Ignored, it is nohup's: the terminal's end is not the run's (a node's parent resets
    # it, sus.with_parent).
    if signal.getsignal(signal.SIGHUP) != signal.SIG_IGN:
        numbers.append(signal.SIGHUP)
    return {number: signal.signal(number, _note) for number in numbers}


def signals_received():
    """How many signals were noted (SIGHUP once)."""
    return len(_received)


def parent_gone():
    """Whether a SIGHUP was noted: the process that started this one has gone."""
    return signal.SIGHUP in _received


def running(context=None):
    """True until a signal is noted or the context shuts down."""
    import rclpy  # here: sus.cli.main imports this module before rclpy is needed

    return not _received and rclpy.ok(context=context)
