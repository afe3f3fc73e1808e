"""How the Spinner waits for a real-time deadline, without DDS: an executor stand-in whose
callbacks become ready at given times on the monotonic clock."""

import time

import pytest

from sus.nodes import pacing
from sus.nodes.pacing import EXECUTOR_PERIOD_NS, READY, LockstepPacer, Spinner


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
    # The last one due well after the deadline: a loaded machine may wake the wait late.
    executor = Executor([now + 2_000_000, now + 5_000_000, now + 300_000_000])
    Spinner(executor).wait_until(deadline)
    assert time.monotonic_ns() >= deadline
    assert [ready for ready, _ in executor.served_at] == [now + 2_000_000, now + 5_000_000]
    assert all(served >= ready for ready, served in executor.served_at)
    assert executor.pending == [now + 300_000_000]   # due after the deadline: left for later


def test_a_wait_blocks_between_callbacks_instead_of_polling():
    now = time.monotonic_ns()
    executor = Executor([now + 1_000_000])
    Spinner(executor).wait_until(now + 10_000_000)
    # One call per callback and one to the deadline, give or take the clock's last
    # microseconds: nowhere near one call per microsecond.
    assert executor.calls <= 5


def test_a_wait_called_late_serves_the_executor_now_and_then():
    # A loop fallen behind its deadlines must still answer a parameter set (sus switch),
    # without polling its executor at every step.
    now = time.monotonic_ns()
    executor = Executor([now - 2_000_000, now - 1_000_000, now + 50_000_000])
    spinner = Spinner(executor)
    started = time.monotonic_ns()
    spinner.wait_until(now - 500_000)
    spinner.wait_until(now - 400_000)   # late again, within EXECUTOR_PERIOD_NS
    assert time.monotonic_ns() - started < 20_000_000   # returned, not waiting for more
    assert [ready for ready, _ in executor.served_at] == [now - 2_000_000]
    assert executor.calls == 1


class Readers:
    """OwnReaders stand-in: messages that arrive at given times on the monotonic clock."""

    def __init__(self, arriving_at_ns):
        self.arriving = sorted(arriving_at_ns)
        self.taken = []
        self.waits = 0
        self.served = []   # the subscriptions each serve was asked for

    def wait(self, timeout_ns):
        self.waits += 1
        end = time.monotonic_ns() + timeout_ns
        wake = min(self.arriving[0], end) if self.arriving else end
        time.sleep(max(wake - time.monotonic_ns(), 0) * 1e-9)

    def serve(self, subscriptions=None):
        self.served.append(subscriptions)
        while self.arriving and self.arriving[0] <= time.monotonic_ns():
            self.taken.append(self.arriving.pop(0))


@pytest.fixture
def rclpy_running(monkeypatch):
    """Waits for a condition end on shutdown: here rclpy is never initialised."""
    monkeypatch.setattr(pacing, 'running', lambda: True)


def test_a_wait_for_a_condition_wakes_for_each_message_and_serves_the_executor_between(
        rclpy_running):
    now = time.monotonic_ns()
    readers = Readers([now + 1_000_000, now + 2_000_000, now + 800_000_000])
    executor = Executor([now + 500_000])
    found = Spinner(executor, readers).wait_for(lambda n: len(readers.taken) >= n, 2,
                                                now + 1_000_000_000)
    elapsed = time.monotonic_ns() - now
    assert found == READY
    assert elapsed < 400_000_000   # woken by the second message
    assert readers.taken == [now + 1_000_000, now + 2_000_000]
    # Once as the wait began and once a period since: not once a message.
    assert executor.calls <= 1 + elapsed // EXECUTOR_PERIOD_NS


def test_lockstep_counts_no_command_timeout_for_a_road_sample_that_did_not_come(
        rclpy_running):
    # A road stopped: "7 command timeouts (the controller's: those steps applied its last
    # command)" of a controller that answered every state.
    loop = LossyLoop(road_only=[1])
    loop.ready = lambda k: k != 1   # the road's sample for step 1 never comes
    LockstepPacer(Spinner(Executor([])), 100_000_000, 20_000_000).run(loop)
    assert loop.report.counters.timeouts == []
    assert loop.stepped == [0, 1, 2, 3]


@pytest.mark.timed   # counts what a wait did in a few ms of wall time
def test_a_wait_on_readers_serves_the_executor_every_period_and_does_not_poll(rclpy_running):
    now = time.monotonic_ns()
    readers, executor = Readers([]), Executor([now + 15_000_000])
    Spinner(executor, readers).spin_for(3 * EXECUTOR_PERIOD_NS + 5_000_000, lambda: False)
    assert executor.served_at[0][1] - executor.served_at[0][0] < EXECUTOR_PERIOD_NS
    assert 4 <= executor.calls <= 5 and readers.waits <= 6


def test_a_real_time_wait_leaves_the_readers_to_the_loop():
    now = time.monotonic_ns()
    readers = Readers([now + 1_000_000])
    Spinner(Executor([]), readers).wait_until(now + 5_000_000)
    assert readers.waits == 0 and readers.served == []   # the sample did not wake the wait


class Counters:
    def __init__(self):
        self.timeouts = []
        self.steps_spinning = 0

    def timed_out(self, k):
        self.timeouts.append(k)

    def command_checked(self, in_time):
        pass


class Report:
    def __init__(self):
        self.counters = Counters()

    def each_second(self):
        pass

    def work(self):
        pass


class LossyLoop:
    """Four steps whose inputs come at once, but for those of ``lost`` steps, which come
    only when asked again (a sample a best-effort reader lost)."""

    n_steps = 4

    def __init__(self, lost=(), road_only=()):
        self.lost = set(lost)
        self.road_only = set(road_only)   # steps whose command came, but not the road's
        self.asked = []
        self.stepped = []
        self.report = Report()

    def publish_state(self, k):
        pass

    def state_sent(self):
        pass

    def ready(self, k):
        return k not in self.lost or k in self.asked

    def commanded(self, k):
        return self.ready(k) or k in self.road_only

    def ask_again(self, k):
        self.asked.append(k)

    def step(self, k):
        self.stepped.append(k)


def test_lockstep_asks_again_for_what_was_lost_and_loses_no_step(rclpy_running):
    loop = LossyLoop(lost=[2])
    LockstepPacer(Spinner(Executor([])), 1_000_000_000, 20_000_000).run(loop)
    assert loop.asked == [2]
    assert loop.stepped == [0, 1, 2, 3]
    assert loop.report.counters.timeouts == []


def test_lockstep_times_out_asking_again_every_retry(rclpy_running):
    loop = LossyLoop()
    loop.ready = lambda k: k != 1   # never comes
    started = time.monotonic_ns()
    LockstepPacer(Spinner(Executor([])), 100_000_000, 20_000_000).run(loop)
    assert time.monotonic_ns() - started >= 100_000_000
    assert loop.report.counters.timeouts == [1]
    assert 3 <= len(loop.asked) <= 5 and set(loop.asked) == {1}
    assert loop.stepped == [0, 1, 2, 3]   # stepped on without it, as the plant does


@pytest.mark.timed   # counts what a wait did in a few ms of wall time
def test_a_spinning_wait_takes_what_comes_without_blocking_and_still_serves_the_executor(
        rclpy_running):
    now = time.monotonic_ns()
    readers = Readers([now + 3_000_000 + n * 4_000_000 for n in range(5)])
    executor = Executor([now + 5_000_000])
    found = Spinner(executor, readers).wait_for(lambda n: len(readers.taken) >= n, 5,
                                                now + 1_000_000_000, spin_ns=50_000_000)
    assert found == READY and len(readers.taken) == 5
    assert readers.waits == 0   # never blocked
    # Served as the spin began and when due again, not on each turn of the spin.
    assert [ready for ready, _ in executor.served_at] == [now + 5_000_000]
    assert 2 <= executor.calls <= 3


def test_a_spin_that_ends_without_the_message_blocks_for_it(rclpy_running):
    now = time.monotonic_ns()
    readers = Readers([now + 6_000_000])
    found = Spinner(Executor([]), readers).wait_for(lambda n: len(readers.taken) >= n, 1,
                                                    now + 1_000_000_000, spin_ns=2_000_000)
    assert found == READY and readers.taken == [now + 6_000_000]
    assert readers.waits == 1   # blocked once the spin ended, until it came


class Clock:
    """A monotonic clock stand-in whose steps take ``blocked_ns`` each while the waits
    block and ``spun_ns`` while they spin."""

    def __init__(self, waits, blocked_ns, spun_ns):
        self.waits, self.blocked_ns, self.spun_ns = waits, blocked_ns, spun_ns
        self.now = 0

    def __call__(self):
        return self.now

    def step(self, k):
        spin = self.waits.spin_ns(k)
        self.now += self.spun_ns if spin else self.blocked_ns
        return spin


@pytest.mark.parametrize(('blocked_ns', 'spun_ns', 'then_spinning'), [
    (200_000, 130_000, True),   # a CPU free for the controller: spinning saves the wake-up
    (300_000, 600_000, False),   # none: spinning starves it
])
def test_lockstep_waits_spin_only_where_timing_both_found_it_faster(blocked_ns, spun_ns,
                                                                    then_spinning):
    waits = pacing.SpinOrBlock(trial_steps=10, every=100)
    clock = Clock(waits, blocked_ns, spun_ns)
    waits.clock = clock
    trial = [bool(clock.step(k)) for k in range(20)]
    assert trial == [True] * 10 + [False] * 10   # each way in turn
    assert [bool(clock.step(k)) for k in range(20, 100)] == [then_spinning] * 80
    # Timed again each period: the faster way then is the one kept.
    clock.blocked_ns, clock.spun_ns = spun_ns, blocked_ns
    assert [bool(clock.step(k)) for k in range(100, 200)][20:] == [not then_spinning] * 80


def test_lockstep_counts_the_steps_whose_wait_spun(rclpy_running):
    loop = LossyLoop()
    pacer = LockstepPacer(Spinner(Executor([]), Readers([])), 1_000_000_000, 20_000_000)
    pacer.waits = pacing.SpinOrBlock(trial_steps=1, every=100)
    pacer.run(loop)
    # Step 0's wait spun (the trial's), step 1's blocked, those of steps 2 to 4 (the last
    # state) as the trial chose.
    assert loop.report.counters.steps_spinning in (1, 4)


def test_lockstep_lets_its_readers_catch_up_every_backlog_steps(rclpy_running):
    loop = LossyLoop()
    looked = []   # (step about to be published, acknowledged)

    def acknowledged():
        looked.append(len(loop.stepped))
        return len(looked) % 3 == 0   # a recorder two looks behind each time

    loop.acknowledged = acknowledged
    LockstepPacer(Spinner(Executor([]), Readers([])), 1_000_000_000, 20_000_000,
                  backlog_steps=2).run(loop)
    assert looked == [2, 2, 2, 4, 4, 4]   # before states 2 and 4, until caught up
    assert loop.stepped == [0, 1, 2, 3]


def test_lockstep_steps_on_when_its_readers_do_not_catch_up_within_the_timeout(rclpy_running):
    loop = LossyLoop()
    loop.acknowledged = lambda: False   # a recorder stopped (SIGSTOP)
    started = time.monotonic_ns()
    LockstepPacer(Spinner(Executor([]), Readers([])), 30_000_000, 20_000_000,
                  backlog_steps=2).run(loop)
    assert time.monotonic_ns() - started >= 2 * 30_000_000
    assert loop.stepped == [0, 1, 2, 3] and loop.report.counters.timeouts == []
