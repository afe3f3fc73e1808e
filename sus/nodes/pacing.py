"""How the nodes wait: serving their executor's callbacks until a deadline, a condition,
a timeout or shutdown.

``Spinner`` is the one strategy every wait here goes through (spin_once with timeouts,
blocked in the executor between callbacks; a short spin on the clock before a real-time
deadline), so that changing it changes all of them. On it,
``DeadlinePacer`` runs the plant's steps in real time and ``LockstepPacer`` in lockstep,
whose waits ``SpinOrBlock`` chooses to spin or block by timing both.
"""

import time

from sus.nodes.realtime import place_threads
from sus.nodes.stopping import running

# An idle vCPU wakes some 30 us after its timer (more under load): a real-time wait blocks
# until this long before its deadline and spins on the clock for the rest, serving nothing.
WAKE_EARLY_NS = 80_000
# A node whose messages come through its own readers still answers its services (a
# parameter set, sus switch's handover) within this long while it waits on those readers,
# or while its loop runs late.
EXECUTOR_PERIOD_NS = 10_000_000
SERVE_TIMEOUT_NS = 100_000_000
REPORT_NS = 1_000_000_000   # a loop reports at 1 Hz of wall time
# A lockstep step waits for its command blocked on its readers, woken when it comes, or
# spinning on them for up to SPIN_NS. Spinning saves the wake-up (a context switch: lockstep
# ran 1.5x faster on a 2-core VM) when a CPU is free for the controller, and starves the
# controller's DDS threads when none is (two node sets on two CPUs ran at half speed). So
# both are timed, TRIAL_STEPS steps each, every TRIAL_EVERY steps.
SPIN_NS = 500_000
TRIAL_STEPS = 250
TRIAL_EVERY = 10_000
# Lockstep outruns a recorder: every BACKLOG_STEPS steps it waits until its reliable readers
# have acknowledged all it published, looking every ACK_POLL_NS. Unbounded, the backlog grew
# until a recorder starved of CPU was given up on by the transport (its lease ran out), and
# Fast DDS slowed down with it (5000 to 500 steps a second over 40 s).
BACKLOG_STEPS = 1000
ACK_POLL_NS = 1_000_000

# What Spinner.wait_for found.
READY = 'ready'
TIMED_OUT = 'timed out'
STOPPED = 'stopped'   # by a signal or shutdown


class Spinner:
    """Serves the callbacks of ``executor`` (rclpy) while a node waits, and the messages of
    its ``readers`` (sus.nodes.readers.OwnReaders), if it has any.

    A wait for a condition or a time (spin_for, wait_for) blocks on the readers, handing
    each message to its handler as it comes, and serves the executor every
    EXECUTOR_PERIOD_NS. A real-time wait (wait_until) wakes for the executor alone: the
    loop takes what its readers hold once its state is out (``DeadlinePacer``).

    EventsExecutor.spin() is avoided: it does not serve callbacks reliably in this rclpy;
    spin_once with a timeout does.
    """

    def __init__(self, executor, readers=None):
        self.executor = executor
        self.readers = readers
        self._executor_due_ns = 0
        self._spun = False

    def serve(self):
        """Spin until a signal or shutdown."""
        while running():
            self._serve(SERVE_TIMEOUT_NS)

    def spin_for(self, duration_ns, done):
        """Serve callbacks for up to ``duration_ns`` or until ``done()``; False on shutdown."""
        end = time.monotonic_ns() + duration_ns
        while not done():
            remaining = end - time.monotonic_ns()
            if remaining <= 0:
                break
            self._serve(remaining)
        return running()

    def repeat_until(self, done, period_ns, *actions):
        """Call each of ``actions`` every ``period_ns`` until ``done()``, serving callbacks
        in between; False if a signal or shutdown came first."""
        while not done():
            for action in actions:
                action()
            if not self.spin_for(period_ns, done):
                return False
        return True

    def wait_until(self, deadline_ns):
        """Serve the executor's callbacks as they come until ``deadline_ns`` on the
        monotonic clock; return just after it.

        Blocked in the executor until WAKE_EARLY_NS before it (a wake-up per callback and
        one for the deadline, none spent polling), then spinning on the clock alone: a
        callback due in those last microseconds waits for the next step's wait. Called
        late, it serves the executor if it is due (EXECUTOR_PERIOD_NS) and returns.
        """
        executor = self.executor
        now = time.monotonic_ns()
        if deadline_ns - WAKE_EARLY_NS <= now and now >= self._executor_due_ns:
            self._serve_executor(now)
        while (remaining := deadline_ns - WAKE_EARLY_NS - time.monotonic_ns()) > 0:
            executor.spin_once(timeout_sec=remaining * 1e-9)
        while time.monotonic_ns() < deadline_ns:
            pass

    def wait_for(self, ready, argument, end_ns, spin_ns=0):
        """Serve callbacks until ``ready(argument)`` (no closure to make per call) or
        ``end_ns`` on the monotonic clock: READY, TIMED_OUT or STOPPED. For its first
        ``spin_ns`` it spins on its readers, taking what they hold, instead of blocking."""
        if spin_ns and self.readers is not None:
            self._spin(ready, argument, min(end_ns, time.monotonic_ns() + spin_ns))
        while not ready(argument):
            if not running():
                return STOPPED
            remaining = end_ns - time.monotonic_ns()
            if remaining <= 0:
                return TIMED_OUT
            self._serve(remaining)
        return READY

    def _spin(self, ready, argument, end_ns):
        serve = self.readers.serve
        while not ready(argument) and (now := time.monotonic_ns()) < end_ns:
            if now >= self._executor_due_ns:
                self._serve_executor(now)
            serve()

    def _serve(self, timeout_ns):
        """Block for up to ``timeout_ns`` until something comes, and serve it."""
        readers = self.readers
        if readers is None:
            self._spin_once(timeout_ns * 1e-9)
            return
        now = time.monotonic_ns()
        if now >= self._executor_due_ns:
            self._serve_executor(now)
        readers.wait(min(timeout_ns, self._executor_due_ns - now))
        readers.serve()

    def _serve_executor(self, now_ns):
        self._spin_once(0.0)
        self._executor_due_ns = now_ns + EXECUTOR_PERIOD_NS

    def _spin_once(self, timeout_s):
        self.executor.spin_once(timeout_sec=timeout_s)
        if not self._spun:
            # The executor starts its timers' thread at its first spin, which may come after
            # the node took its real-time priority: below the loop, as every other thread.
            place_threads()
            self._spun = True


class DeadlinePacer:
    """Real time: step k is due at start + k · ``period_ns`` on the monotonic clock, however
    late the previous one ended, so that a run never drifts (lateness is counted, not
    absorbed).
    """

    def __init__(self, spinner, period_ns):
        self.spinner = spinner
        self.period_ns = period_ns

    def run(self, loop):
        """Run ``loop``'s steps (see PlantNode) until its last or shutdown: at step k state k
        goes out, the loop takes what came in since the last step (``take_inputs``), then
        the model advances with the latest command, which answers state k - 1 when the
        controller kept up: a one-step delay, as in a vehicle.
        """
        period = self.period_ns
        counters, report = loop.report.counters, loop.report
        start = time.monotonic_ns() + period
        next_report = start + REPORT_NS
        k = 0
        while running():
            deadline = start + k * period
            self.spinner.wait_until(deadline)
            counters.state_out(loop.publish_state(k) - deadline, period)
            if k == loop.n_steps:
                loop.state_sent()
                break
            loop.take_inputs()   # once the state is out: taking costs it no lateness
            loop.state_sent()   # after: what was taken came before state k
            if k > 0:
                counters.command_checked(loop.answered(k - 1))
            loop.step(k)
            end = time.monotonic_ns()
            if end > deadline + period:
                counters.overruns += 1
            if end >= next_report:
                report.each_second()
                next_report += REPORT_NS
            report.work()
            k += 1


class SpinOrBlock:
    """Whether a lockstep step's wait spins (``spin_ns``), timed both ways as the run goes:
    every ``every`` steps, ``trial_steps`` steps spinning, then as many blocking; the
    faster holds until the next trial. The first steps of a run are slower (first calls):
    they fall on the spinning ones, so that a doubt leaves the waits blocking."""

    def __init__(self, trial_steps=TRIAL_STEPS, every=TRIAL_EVERY, clock=time.monotonic_ns):
        self.trial_steps, self.every, self.clock = trial_steps, every, clock
        self.spinning = False
        self._spinning_from = self._blocking_from = 0

    def spin_ns(self, k):
        """How long step ``k``'s wait spins before it blocks [ns]."""
        phase = k % self.every
        if phase == 0:
            self._spinning_from, self.spinning = self.clock(), True
        elif phase == self.trial_steps:
            self._blocking_from, self.spinning = self.clock(), False
        elif phase == 2 * self.trial_steps:
            now = self.clock()
            self.spinning = self._blocking_from - self._spinning_from < now - self._blocking_from
        return SPIN_NS if self.spinning else 0


class LockstepPacer:
    """Lockstep: step k waits until ``loop.ready(k)`` (its command and road sample are in),
    for ``timeout_ns`` of wall time at most (a timeout, counted), then steps. Every
    ``retry_ns`` of the wait it calls ``loop.ask_again(k)``: a loop's reader takes best
    effort, and a lost sample is asked for again rather than waited for. Every
    ``backlog_steps`` steps it waits, for ``timeout_ns`` at most, until
    ``loop.acknowledged()``: a recorder has caught up.
    """

    def __init__(self, spinner, timeout_ns, retry_ns, backlog_steps=BACKLOG_STEPS):
        self.spinner = spinner
        self.timeout_ns = timeout_ns
        self.retry_ns = retry_ns
        self.backlog_steps = backlog_steps
        self.waits = SpinOrBlock()

    def run(self, loop):
        """Run ``loop``'s steps (see PlantNode) until its last or shutdown: the numbers of
        sus.simulation.simulate."""
        counters, report = loop.report.counters, loop.report
        ready = loop.ready   # bound once: no method object made per step
        spin_ns = self.waits.spin_ns
        next_report = time.monotonic_ns() + REPORT_NS
        k = 0
        while running():
            if k and k % self.backlog_steps == 0:
                self._wait_for_acknowledgements(loop)
            loop.publish_state(k)
            loop.state_sent()
            spin = spin_ns(k)
            counters.steps_spinning += spin > 0
            found = self._wait(loop, ready, k, spin)
            if found == STOPPED:
                break   # nothing counted
            if found == TIMED_OUT and not loop.commanded(k):
                counters.timed_out(k)
            else:   # in time; a road sample that did not come counts as late in the step
                counters.command_checked(True)
            if k == loop.n_steps:
                break
            loop.step(k)
            if time.monotonic_ns() >= next_report:
                report.each_second()
                next_report += REPORT_NS
            report.work()
            k += 1

    def _wait_for_acknowledgements(self, loop):
        end = time.monotonic_ns() + self.timeout_ns
        while not loop.acknowledged() and time.monotonic_ns() < end:
            if not self.spinner.spin_for(ACK_POLL_NS, _never):
                return

    def _wait(self, loop, ready, k, spin_ns):
        end = time.monotonic_ns() + self.timeout_ns
        while True:
            found = self.spinner.wait_for(ready, k, min(end, time.monotonic_ns() + self.retry_ns),
                                          spin_ns)
            if found != TIMED_OUT or time.monotonic_ns() >= end:
                return found
            loop.ask_again(k)
            spin_ns = 0   # asked again: the answer is a retry away


def _never():
    return False
