"""The plant's account of a run: the loop's counters, and what /diagnostics and the log
say of them and of the arbiter's (docs/topics.md, "/diagnostics"): the ``plant: loop`` and
``plant: controller`` statuses, the run summary, the arbiter's events and the faults counted
since they were last logged. All of it outside the loop's step: a log call there would cost
hundreds of microseconds.

The keys are those sus.topics parses back (LoopStatus.KEYS, ControllerStatus.KEYS).
"""

import re
import time
from collections import deque
from dataclasses import dataclass, field

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue

from sus.nodes import graph
from sus.nodes.arbiter import OWNER, RESUME, SPOOFED, SWAP, TRIP
from sus.nodes.quick_log import QuickLog
from sus.nodes.realtime import Histogram
from sus.topics import CONTROLLER, LOOP, NS_PER_S, ControllerStatus, LoopStatus, status_name

LOOP_KEYS = LoopStatus.KEYS
CONTROLLER_KEYS = ControllerStatus.KEYS
# Each published at once in the controller status.
STATUS_EVENTS = (OWNER, SWAP, SPOOFED)
# Published at most once this often, the latest state and counts, WATCHDOG_STATUS_NS after
# the last status when they come sooner: a watchdog tripping and resuming every few steps
# would otherwise publish a status (some 0.5 ms of the loop) each time, making the loop
# later still.
WATCHDOG_EVENTS = (TRIP, RESUME)
WATCHDOG_STATUS_NS = 100_000_000
MAX_EVENT_LINES = 5                    # logged each second, one a step
INFO, WARNING, ERROR = 'info', 'warning', 'error'   # the severities of its log lines


@dataclass
class LoopCounters:
    """What the plant's loop counts over a run (the arbiter counts the commands); the
    window is the last second's. Lateness (state k out after its deadline) and latency
    (state k out to the command answering it received, Arbiter.latency_ns) in ns."""

    lateness: Histogram = field(default_factory=Histogram)
    lateness_window: Histogram = field(default_factory=Histogram)
    latency: Histogram = field(default_factory=Histogram)
    latency_window: Histogram = field(default_factory=Histogram)
    window_steps: int = 0
    steps: int = 0
    overruns: int = 0
    missed_steps: int = 0
    commands_checked: int = 0
    commands_in_time: int = 0
    command_timeouts: int = 0
    last_timeout_step: int = -1
    road_late: int = 0
    road_late_before_window: int = 0   # road_late when the window began
    road_rejected: int = 0
    road_foreign: int = 0   # samples of a writer other than the road's, never stepped on
    behind: bool = False   # the state of the step being taken went out a step or more late
    # Steps in fail-safe while behind: the plant, stopped or starved, catching up faster
    # than any controller answers, not the controller's doing.
    fail_safe_behind: int = 0
    steps_spinning: int = 0   # lockstep steps whose wait spun (sus.nodes.pacing)

    def state_out(self, lateness_ns, period_ns):
        """A state went out ``lateness_ns`` after its deadline."""
        self.lateness.add(lateness_ns)
        self.lateness_window.add(lateness_ns)
        self.behind = lateness_ns >= period_ns
        self.missed_steps += self.behind

    def answered(self, latency_ns):
        """The command answering the newest state came ``latency_ns`` after it."""
        self.latency.add(latency_ns)
        self.latency_window.add(latency_ns)

    def command_checked(self, in_time):
        self.commands_checked += 1
        self.commands_in_time += in_time

    def timed_out(self, k):
        """Lockstep: step ``k`` had no command within command_timeout_s."""
        self.command_checked(False)
        self.command_timeouts += 1
        self.last_timeout_step = k

    def stepped(self):
        self.steps += 1
        self.window_steps += 1

    @property
    def window_road_late(self):
        """Steps of the window taken on a stale road (the sample for their end missing)."""
        return self.road_late - self.road_late_before_window

    def clear_window(self):
        self.lateness_window.clear()
        self.latency_window.clear()
        self.window_steps = 0
        self.road_late_before_window = self.road_late


def _percentiles(values):
    return '/'.join(f'{v:.0f}' for v in values)


def run_summary(mode, counters, arbiter, step_s, started_ns):
    """The run's figures, as (key, value) strings: the ``plant: loop`` values but the
    window's, and the run's last log line. ``started_ns``: monotonic start, None before."""
    counts = arbiter.counts
    keys = LOOP_KEYS
    return [
        (keys['mode'], mode),
        (keys['sim_time_s'], f'{arbiter.state_step * step_s:.3f}'),
        (keys['steps'], str(counters.steps)),
        (keys['wall_time_s'], f'{(time.monotonic_ns() - started_ns) / NS_PER_S:.3f}'
         if started_ns else '0'),
        (keys['lateness_us'], _percentiles(counters.lateness.summary(50, 99, 99.9))),
        (keys['overruns'], str(counters.overruns)),
        (keys['missed_steps'], str(counters.missed_steps)),
        (keys['latency_us'], _percentiles(counters.latency.summary(50, 99))),
        (keys['commands_in_time_percent'],
         f'{100.0 * counters.commands_in_time / max(counters.commands_checked, 1):.3f}'),
        (keys['commands_received'], str(counts.received)),
        (keys['commands_rejected'], str(counts.rejected)),
        (keys['last_rejection'], counts.last_rejection),
        (keys['commands_stale'], str(counts.stale)),
        (keys['command_timeouts'], str(counters.command_timeouts)),
        (keys['road_samples_late'], str(counters.road_late)),
        (keys['road_samples_rejected'], str(counters.road_rejected)),
        (keys['road_samples_foreign'], str(counters.road_foreign)),
        (keys['fail_safe_steps_behind'], str(counters.fail_safe_behind)),
        (keys['steps_spinning'], str(counters.steps_spinning)),
    ]


def window_summary(counters):
    """The last second's figures, as (key, value) strings of the ``plant: loop`` status; its
    road samples late an int besides (the status's level and message say them)."""
    keys = LOOP_KEYS
    road_late = counters.window_road_late
    return road_late, [
        (keys['window_steps'], str(counters.window_steps)),
        (keys['window_lateness_us'], _percentiles(counters.lateness_window.summary(50, 99))),
        (keys['window_latency_us'], _percentiles(counters.latency_window.summary(50, 99))),
        (keys['window_road_samples_late'], str(road_late)),
    ]


def loop_status(node, mode, window, counters, arbiter, step_s, started_ns, other_runs='',
                run_id=''):
    """``<node>: loop``: the loop timing of the last second (``window``, window_summary's)
    and of the whole run; WARN once there are missed steps, command timeouts, rejected
    commands or road samples of another writer, and while road samples come late (in the
    last second), the message naming each with its count; ERROR while ``other_runs``
    (sus.nodes.graph) says another run shares the domain, the message first."""
    window_road_late, window_values = window
    rejected = arbiter.counts.rejected
    problems = [f'{count} {what}' for count, what in (
        (counters.missed_steps, 'missed steps'), (counters.command_timeouts, 'command timeouts'),
        (rejected, 'commands rejected'),
        (counters.road_foreign, 'road samples of another writer ignored'),
        (window_road_late, 'road samples late in the last second')) if count]
    if other_runs:
        problems.insert(0, f'another run on this ROS domain: {other_runs}')
    keys = LOOP_KEYS
    values = window_values + run_summary(mode, counters, arbiter, step_s, started_ns) + [
        (keys['other_runs'], other_runs),
        (keys['run_id'], run_id),
    ]
    level = DiagnosticStatus.ERROR if other_runs else \
        DiagnosticStatus.WARN if problems else DiagnosticStatus.OK
    return DiagnosticStatus(
        name=status_name(node, LOOP), hardware_id=node, level=level,
        message=', '.join(problems) or 'ok',
        values=[KeyValue(key=key, value=value) for key, value in values])


def controller_status(node, arbiter):
    """``<node>: controller``: which controller the plant follows, its swaps, and the
    watchdog; ERROR while the fail-safe current is applied, or once a writer of another node
    commanded under the owner's name (an impersonation) or a second writer did, WARN before
    the first controller and after a fail-safe event."""
    counts = arbiter.counts
    fail_safe = f'fail-safe {arbiter.fail_safe_current[0]:g} A'
    engaged = arbiter.fail_safe_since is not None
    if engaged:
        level = DiagnosticStatus.ERROR
        message = f'{fail_safe} since step {arbiter.fail_safe_since}: {arbiter.fail_safe_cause}'
    elif counts.impersonations:
        level = DiagnosticStatus.ERROR
        message = f'{counts.last_impersonation} ({counts.impersonations} commands)'
    elif counts.duplicates:
        level, message = DiagnosticStatus.ERROR, counts.last_duplicate
    elif arbiter.source is None:
        level, message = DiagnosticStatus.WARN, f'no controller yet: {fail_safe}'
    elif counts.fail_safe_events:
        level = DiagnosticStatus.WARN
        message = f'following {arbiter.source}, after {counts.fail_safe_events} fail-safe events'
    else:
        level, message = DiagnosticStatus.OK, f'following {arbiter.source}'
    keys = CONTROLLER_KEYS
    values = [
        (keys['controller'], arbiter.source or ''),
        (keys['owner'], arbiter.owner or ''),
        (keys['step'], str(arbiter.state_step)),
        (keys['command_step'], str(arbiter.command_step)),
        (keys['fail_safe'], 'engaged' if engaged else 'off'),
        (keys['fail_safe_since_step'], str(arbiter.fail_safe_since) if engaged else ''),
        (keys['fail_safe_current_A'], f'{arbiter.fail_safe_current[0]:g}'),
        (keys['watchdog_timeout_steps'], str(arbiter.watchdog_steps)),
        (keys['fail_safe_events'], str(counts.fail_safe_events)),
        (keys['fail_safe_steps'], str(counts.fail_safe_steps)),
        (keys['last_fail_safe'], counts.last_fail_safe),
        (keys['swaps'], str(counts.swaps)),
        (keys['last_swap'], counts.last_swap),
        (keys['last_swap_gap_steps'], str(counts.swap_gap_last)),
        (keys['last_swap_gap_before_first_command_steps'], str(counts.swap_gap_before_last)),
        (keys['largest_swap_gap_steps'], str(counts.swap_gap_max)),
        (keys['commands_late'], str(counts.late)),
        (keys['commands_ignored'], str(counts.ignored)),
        (keys['commands_of_strangers_ignored'], str(counts.strangers)),
        (keys['last_stranger'], counts.last_stranger),
        (keys['commands_duplicated'], str(counts.duplicates)),
        (keys['last_duplicate'], counts.last_duplicate),
        (keys['commands_impersonated'], str(counts.impersonations)),
        (keys['last_impersonation'], counts.last_impersonation),
        (keys['commands_of_writers_not_yet_named'], str(counts.unnamed)),
    ]
    return DiagnosticStatus(name=status_name(node, CONTROLLER), hardware_id=node, level=level,
                            message=message,
                            values=[KeyValue(key=key, value=value) for key, value in values])


class FaultLog:
    """The faults counted since the last ``news``, one line per kind, the latest of each:
    logged outside the loop's step, at most as often as ``news`` is asked."""

    def __init__(self):
        self.logged = (0, 0, 0, 0)   # rejected, late, ignored commands, command timeouts

    def news(self, counters, arbiter):
        counts = arbiter.counts
        now = (counts.rejected, counts.late, counts.ignored, counters.command_timeouts)
        lines = [line for count, logged, line in zip(now, self.logged, (
            f'command rejected: {counts.last_rejection}', counts.last_late, counts.last_ignored,
            f'step {counters.last_timeout_step}: no command within command_timeout_s, '
            'stepping with the last one'), strict=True) if count > logged]
        self.logged = now
        return lines


def _call(function):
    """``function()`` as a part of the 1 Hz work (PlantReport.work): called at its turn."""
    function()
    yield


class PlantReport:
    """What the plant says of its run, on /diagnostics and in its log.

    Parameters
    ----------
    node : rclpy Node (the plant): its name, its logger
    publisher : its /diagnostics publisher
    stamp : builtin_interfaces Time the statuses are stamped with (the newest state's)
    mode : 'realtime' or 'lockstep'
    step_s : the plant step [s]
    arbiter : sus.nodes.arbiter.Arbiter of the plant
    clock : the monotonic clock [ns] (time.monotonic_ns)
    learn_writers : called with the 1 Hz work, once a second: the plant learns the writers
        of its command topic from the graph (none: nothing)
    log : where its lines go (default: sus.nodes.quick_log.QuickLog of the node's logger)

    Attributes
    ----------
    counters : LoopCounters
        The loop's, from ``start_run`` on.
    started_ns : int or None
        Monotonic time the run's steps started at.
    """

    def __init__(self, node, publisher, stamp, mode, step_s, arbiter, clock=time.monotonic_ns,
                 run_id='', learn_writers=None, log=None):
        self.node = node
        self.learn_writers = learn_writers
        self.run_id = run_id
        self.clock = clock
        self.name = node.get_name()
        self.log = QuickLog(node.get_logger()) if log is None else log
        self.publisher = publisher
        self.stamp = stamp
        self.mode = mode
        self.step_s = step_s
        self.arbiter = arbiter
        self.started_ns = None
        self.other_runs = ''       # what the graph said of other runs, last time asked
        self.logged_events = []   # taken from the arbiter, not logged yet
        # When a controller status last went out (none yet), and whether a trip or
        # resumption since then is still to be told.
        self.status_sent_ns = -WATCHDOG_STATUS_NS
        self.status_owed = False
        self.pending = deque()    # the 1 Hz work not done yet (each_second): iterators
        self.start_run()

    def start_run(self):
        """Count afresh (the arbiter too): nothing before the run is counted."""
        self.counters = LoopCounters()
        self.arbiter.start_run()
        self.fault_log = FaultLog()

    def events(self):
        """Take the arbiter's events, to log with the next ``log``; publish the controller
        status at once on each handover, swap and duplicate, and on a trip or resumption
        once WATCHDOG_STATUS_NS have passed since the last status (``work`` sends it then)."""
        for event in self.arbiter.drain_events():
            self.logged_events.append(event)
            if event.kind in STATUS_EVENTS:
                self._publish(controller_status(self.name, self.arbiter))
            elif event.kind in WATCHDOG_EVENTS:
                self.status_owed = True
        self._send_owed_status()

    def new_reader(self):
        """A new reader of /diagnostics (``sus switch`` starting, which waits for it): the
        controller status goes out with the next step's work, not at the next second."""
        self.status_owed = True

    def _send_owed_status(self):
        """Publish the controller status if one is owed (a trip, a resumption, a new reader)
        and due; whether it did."""
        if self.status_owed and self.clock() - self.status_sent_ns >= WATCHDOG_STATUS_NS:
            self._publish(controller_status(self.name, self.arbiter))
            return True
        return False

    def waiting(self):
        """What the plant does while it waits to start (the handshake): the events logged,
        and the controller status told to a new reader of /diagnostics, so that ``sus
        switch`` started meanwhile need not wait for the run."""
        self.log_events()
        self._send_owed_status()

    def log_events(self):
        """Log the events (at most MAX_EVENT_LINES) and the faults counted since the last
        call, at once (outside the loop)."""
        for severity, text in self._news():
            self._log(severity, text)

    def _news(self):
        """[(severity, line)] of the events and faults since the last call."""
        self.events()
        lines = [(ERROR if event.kind in (TRIP, SPOOFED) else INFO, event.text)
                 for event in self.logged_events[:MAX_EVENT_LINES]]
        if len(self.logged_events) > MAX_EVENT_LINES:
            lines.append((WARNING, f'and {len(self.logged_events) - MAX_EVENT_LINES} more '
                                   'events (swaps, fail-safe events: see /diagnostics)'))
        self.logged_events.clear()
        return lines + [(WARNING, line)
                        for line in self.fault_log.news(self.counters, self.arbiter)]

    def _log(self, severity, text):
        getattr(self.log, severity)(text)

    def each_second(self):
        """Queue the 1 Hz work, done a part a step by ``work``: what the graph says of other
        runs on the domain, a topic a step, and of the command topic's writers
        (``learn_writers``); the loop timing of the last second, then of the whole run, then
        both statuses published on /diagnostics; then the log.

        Each part takes 100 to 300 us of a step's idle time (2-core VM). The graph's topics
        at once took 500 us, the statuses built and published at once 650 us, a line logged
        through rclpy's logger 460 us: steps late by a millisecond each second, more with a
        line per event. All at once, 1 to 10 ms: a missed step or more every second.
        """
        self.pending.append(self._check_graph())
        if self.learn_writers is not None:
            self.pending.append(_call(self.learn_writers))
        self.pending.extend((self._publish_statuses(), _call(self.log_events)))

    def work(self):
        """Send a trip's or resumption's status once it is due, or do the next part of the
        queued 1 Hz work, if any (the loops call it each step): one publish a step. A part
        is what one of the iterators queued does up to its next ``yield``."""
        if self._send_owed_status():
            return
        while self.pending:
            try:
                return next(self.pending[0])
            except StopIteration:
                self.pending.popleft()

    def _check_graph(self):
        found = {}
        for topic in graph.WATCHED_TOPICS:
            found.update(graph.writers(self.node, (topic,)))
            yield
        other_runs = graph.other_runs(found, graph.IN_A_RUN)
        if other_runs and other_runs != self.other_runs:
            self.log.error(f'another run on this ROS domain: {other_runs}')
        self.other_runs = other_runs

    def _publish_statuses(self):
        window = window_summary(self.counters)
        self.counters.clear_window()   # the steps from now on count in the next window
        yield
        loop = loop_status(self.name, self.mode, window, self.counters, self.arbiter,
                           self.step_s, self.started_ns, self.other_runs, self.run_id)
        yield
        self._publish(loop, controller_status(self.name, self.arbiter))
        yield

    def run_ended(self):
        """The last statuses, and the run's figures in the log."""
        self.each_second()
        while self.pending:
            self.work()
        summary = run_summary(self.mode, self.counters, self.arbiter, self.step_s,
                              self.started_ns)
        self.log.info('run ended: ' + ', '.join(f'{key} {value}' for key, value in summary))
        self.log.info('controllers: ' + ', '.join(
            f'{pair.key} {pair.value}'
            for pair in controller_status(self.name, self.arbiter).values))

    def _publish(self, *statuses):
        array = DiagnosticArray(status=list(statuses))
        array.header.stamp = self.stamp
        self.publisher.publish(array)
        self.status_sent_ns = self.clock()   # each holds the controller status
        self.status_owed = False


def run_ended_values(log):
    """{key: value} of the two lines PlantReport.run_ended logs, read from the plant's
    ``log`` (its output); {} if it holds neither."""
    values = {}
    for line in re.findall(r'\]: (?:run ended|controllers): (.*)', log):
        for pair in line.split(', '):
            key, _, value = pair.rpartition(' ')
            values[key] = value
    return values
