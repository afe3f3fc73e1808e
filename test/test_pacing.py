"""How the Spinner waits for a real-time deadline, without DDS: an executor stand-in whose
callbacks become ready at given times on the monotonic clock."""

import time

from sus.nodes.pacing import Spinner


class Executor:
    """Runs each callback once it is ready, as EventsExecutor.spin_once does: at most one a
    call, waiting up to ``timeout_sec`` for the next."""

    def __init__(self, ready_at_ns):
        self.pending = sorted(ready_at_ns)
        self.served_at = []   # (ready at, served at) [ns]
        self.calls = 0

    def spin_once(self, timeout_sec):
        self.calls += 1
        end = time.monotonic_ns() + round(timeout_sec * 1e9)
        if self.pending:
            wake = min(self.pending[0], end)
            if wake > time.monotonic_ns():
                time.sleep((wake - time.monotonic_ns()) * 1e-9)
            if self.pending[0] <= time.monotonic_ns():
                self.served_at.append((self.pending.pop(0), time.monotonic_ns()))
                return
        while time.monotonic_ns() < end:
            time.sleep(max(end - time.monotonic_ns(), 0) * 1e-9)


def test_a_wait_returns_at_or_after_its_deadline_having_served_what_came_before():
    now = time.monotonic_ns()
    deadline = now + 20_000_000
    executor = Executor([now + 2_000_000, now + 5_000_000, now + 30_000_000])
    Spinner(executor).wait_until(deadline)
    assert time.monotonic_ns() >= deadline
    assert [ready for ready, _ in executor.served_at] == [now + 2_000_000, now + 5_000_000]
    assert all(served >= ready for ready, served in executor.served_at)
    assert executor.pending == [now + 30_000_000]   # due after the deadline: left for later


def test_a_wait_blocks_between_callbacks_instead_of_polling():
    now = time.monotonic_ns()
    executor = Executor([now + 1_000_000])
    Spinner(executor).wait_until(now + 10_000_000)
    # One call per callback and one to the deadline, give or take the clock's last
    # microseconds: nowhere near one call per microsecond.
    assert executor.calls <= 5


def test_a_wait_called_late_still_takes_what_has_arrived():
    # A loop fallen behind its deadlines must still take its commands and road samples.
    now = time.monotonic_ns()
    executor = Executor([now - 3_000_000, now - 2_000_000, now - 1_000_000, now + 50_000_000])
    started = time.monotonic_ns()
    Spinner(executor).wait_until(now - 500_000)
    assert time.monotonic_ns() - started < 20_000_000   # returned, not waiting for more
    assert [ready for ready, _ in executor.served_at] == \
        [now - 3_000_000, now - 2_000_000, now - 1_000_000]
    assert executor.pending == [now + 50_000_000]
