"""The plant's ``plant: loop`` status, built from its counters without DDS: what raises it to
WARN and what its message says."""

from sus.cli.up import loop_line
from sus.nodes.arbiter import Arbiter
from sus.nodes.graph import WATCHED_TOPICS
from sus.nodes.plant_report import LoopCounters, loop_status, window_summary
from sus.topics import CORNER_NAMES, ERROR, OK, WARN, ControllerStatus, LoopStatus, parse

STEP_NS = 1_000_000


def status_of(counters, other_runs=''):
    """The LoopStatus the plant would publish with ``counters``, parsed back."""
    arbiter = Arbiter(STEP_NS, 3, 1.0, current_max_A=2.0, lockstep=False)
    return parse(loop_status('plant', 'realtime', window_summary(counters), counters, arbiter,
                             STEP_NS / 1e9, None, other_runs))


def test_a_run_without_faults_is_ok():
    status = status_of(LoopCounters())
    assert (status.level, status.message) == (OK, 'ok')
    assert status.window_road_samples_late == 0 and status.road_samples_late == 0


def test_road_samples_late_in_the_window_warn_with_their_count():
    counters = LoopCounters()
    counters.road_late = 12
    status = status_of(counters)
    assert status.level == WARN
    assert status.message == '12 road samples late in the last second'
    assert status.window_road_samples_late == 12 and status.road_samples_late == 12


def test_the_warning_lasts_while_the_road_is_late_the_run_keeps_the_total():
    counters = LoopCounters()
    counters.road_late = 12
    counters.clear_window()
    status = status_of(counters)
    assert (status.level, status.message) == (OK, 'ok')
    assert status.window_road_samples_late == 0 and status.road_samples_late == 12
    counters.road_late += 3
    status = status_of(counters)
    assert status.level == WARN and status.message == '3 road samples late in the last second'
    assert status.road_samples_late == 15


def test_late_road_samples_are_listed_with_the_other_faults():
    counters = LoopCounters()
    counters.missed_steps = 2
    counters.road_late = 5
    status = status_of(counters)
    assert status.level == WARN
    assert status.message == '2 missed steps, 5 road samples late in the last second'


def test_sus_up_shows_what_makes_the_status_warn():
    counters = LoopCounters()
    counters.road_late = 12
    assert loop_line(status_of(counters)).endswith(': 12 road samples late in the last second')


def test_sus_up_shows_no_nan_of_a_window_without_steps():
    # "lateness p50/p99/max nan/nan/0 us" of the status the plant sent as it stopped.
    assert loop_line(status_of(LoopCounters())).startswith(
        '[sim 0.000 s] 0 steps/s, lateness p50/p99/max - us, latency p50/p99/max - us, ')


def test_another_run_on_the_domain_is_an_error_named_first():
    counters = LoopCounters()
    counters.missed_steps = 2
    status = status_of(counters, 'suspension/state is published by /plant, /plant')
    assert status.level == ERROR
    assert status.message == ('another run on this ROS domain: suspension/state is published '
                              'by /plant, /plant, 2 missed steps')
    assert status.other_runs == 'suspension/state is published by /plant, /plant'
    assert status_of(counters).other_runs is None   # the key is there, empty


class Logger:
    """Keeps the lines."""

    def __init__(self):
        self.lines = []

    def info(self, text):
        self.lines.append(('info', text))

    def warning(self, text):
        self.lines.append(('warning', text))

    def error(self, text):
        self.lines.append(('error', text))


class Plant:
    """What PlantReport asks of the plant node: its name, logger and the ROS graph."""

    def __init__(self):
        self.logger = Logger()
        self.graph_queries = 0

    def get_name(self):
        return 'plant'

    def get_logger(self):
        return self.logger

    def resolve_topic_name(self, topic):
        return '/' + topic

    def get_publishers_info_by_topic(self, topic):
        self.graph_queries += 1
        return []


class Diagnostics:
    def __init__(self):
        self.sent = []

    def publish(self, array):
        self.sent.append([parse(status) for status in array.status])


class Tripped:
    """A PlantReport on a fake plant, its arbiter and the test's clock ``now_ns``: the
    watchdog tripped as ``trip`` says."""

    def __init__(self):
        from builtin_interfaces.msg import Time

        from sus.nodes.plant_report import PlantReport
        self.now_ns = 0
        self.arbiter = Arbiter(STEP_NS, 3, 1.0, current_max_A=2.0, lockstep=False)
        self.plant, self.diagnostics = Plant(), Diagnostics()
        self.report = PlantReport(self.plant, self.diagnostics, Time(), 'realtime',
                                  STEP_NS / 1e9, self.arbiter, lambda: self.now_ns,
                                  log=self.plant.logger)
        self.k = 0

    def trip(self, trips):
        """Steps of a controller answering two states, then none for the watchdog's 3 steps
        and more, ``trips`` times; the report takes the events each step, as the plant
        does."""
        for _ in range(6 * trips):
            self.now_ns = self.k * STEP_NS
            self.arbiter.state_sent(self.k, self.now_ns)
            if self.k % 6 < 2:
                self.arbiter.offer('/c', self.k * STEP_NS, list(CORNER_NAMES), [0.5] * 8, [],
                                  self.now_ns)
            self.arbiter.select(self.k)
            self.step_report()

    def answered(self, steps):
        """``steps`` steps of a controller answering each state."""
        for _ in range(steps):
            self.now_ns = self.k * STEP_NS
            self.arbiter.state_sent(self.k, self.now_ns)
            self.arbiter.offer('/c', self.k * STEP_NS, list(CORNER_NAMES), [0.5] * 8, [],
                                  self.now_ns)
            self.arbiter.select(self.k)
            self.step_report()

    def step_report(self):
        # As the plant's step and its loop do.
        if self.arbiter.events:
            self.report.events()
        self.report.work()
        self.k += 1

    def statuses(self):
        return [status for sent in self.diagnostics.sent for status in sent]


def test_the_1_hz_work_is_done_a_part_a_step():
    run = Tripped()
    run.trip(3)
    report, plant, diagnostics = run.report, run.plant, run.diagnostics
    diagnostics.sent.clear()
    plant.logger.lines.clear()
    report.each_second()
    for asked in range(1, len(WATCHED_TOPICS) + 1):
        report.work()      # the graph, a topic a step, for another run
        assert plant.graph_queries == asked and diagnostics.sent == []
    report.work()      # what the graph said, and the window's figures
    report.work()      # the run's
    assert diagnostics.sent == []
    report.work()      # both statuses published
    assert [type(status) for status in diagnostics.sent[0]] == [LoopStatus, ControllerStatus]
    assert plant.logger.lines == []
    report.work()      # the log, at once
    kinds = [kind for kind, _ in plant.logger.lines]
    # following, trip, resumption, trip, resumption, then a trip counted
    assert kinds == ['info', 'error', 'info', 'error', 'info', 'warning']
    assert plant.logger.lines[5] == ('warning', 'and 1 more events (swaps, fail-safe events: '
                                                'see /diagnostics)')
    # Logged at once (outside the loop), the same lines.
    again = Tripped()
    again.trip(3)
    again.report.log_events()
    assert [kind for kind, _ in again.plant.logger.lines] == kinds


def test_the_window_figures_are_those_of_the_steps_before_the_1_hz_work_began():
    run = Tripped()
    counters = run.report.counters
    for _ in range(300):
        counters.stepped()
    run.report.each_second()
    during = 0
    while run.report.pending:   # the steps the work takes count in the next window
        counters.stepped()
        run.step_report()
        during += 1
    loop = next(status for status in run.statuses() if isinstance(status, LoopStatus))
    # Each step in one window or the next: none lost between them, none in both.
    assert loop.window_steps > 300 and counters.window_steps > 0
    assert loop.window_steps + counters.window_steps == 300 + during


def test_a_tripping_watchdog_publishes_a_status_at_once_but_not_each_trip():
    run = Tripped()
    # 20 trips and resumptions within 120 ms (at 5, 11, ... ms): the first at once, the
    # next 100 ms after it (at 105 ms, after 17 trips), the last 100 ms after that.
    run.trip(20)
    run.answered(200)
    statuses = run.statuses()
    assert all(isinstance(status, ControllerStatus) for status in statuses)
    assert [status.fail_safe_events for status in statuses] == [1, 17, 20]
    assert [status.level for status in statuses] == [ERROR, WARN, WARN]


def test_the_1_hz_status_counts_as_one_that_went_out():
    run = Tripped()
    run.trip(1)                           # the trip at 5 ms: a status at once
    run.now_ns = 150 * STEP_NS
    run.report.each_second()
    while not any(isinstance(status, LoopStatus) for status in run.statuses()):
        run.report.work()                 # the 1 Hz statuses, at 150 ms
    run.k = 150
    run.trip(1)                           # a trip at 155 ms: within 100 ms of them
    assert [type(status) for status in run.statuses()] == \
        [ControllerStatus, LoopStatus, ControllerStatus]
    # It is told 100 ms after them, not at the next 1 Hz status.
    run.answered(94)
    assert len(run.statuses()) == 3
    run.answered(10)
    told = run.statuses()[3:]
    assert [(status.fail_safe_events, status.level) for status in told] == [(2, WARN)]


def test_an_owed_status_takes_a_step_of_its_own():
    run = Tripped()
    run.trip(2)                           # trips at 5 ms (told at once) and 11 ms (owed)
    report, plant, diagnostics = run.report, run.plant, run.diagnostics
    sent, queries = len(diagnostics.sent), plant.graph_queries
    run.now_ns = 200 * STEP_NS
    report.each_second()
    report.work()                         # the owed status, and nothing else
    assert [type(s) for s in diagnostics.sent[-1]] == [ControllerStatus]
    assert len(diagnostics.sent) == sent + 1 and plant.graph_queries == queries
    report.work()                         # then the 1 Hz parts, from the graph on
    assert plant.graph_queries > queries


def test_a_new_reader_of_diagnostics_is_told_the_controller_status_with_the_next_step():
    # sus switch waits for it before it swaps: at the next 1 Hz status it waited up to 1 s.
    run = Tripped()
    run.answered(300)
    sent = len(run.diagnostics.sent)
    run.report.new_reader()
    run.report.work()
    assert [type(status) for status in run.diagnostics.sent[sent]] == [ControllerStatus]
    run.report.work()
    assert len(run.diagnostics.sent) == sent + 1   # once, not each step


def test_a_new_reader_of_diagnostics_is_told_the_controller_status_before_the_run_too():
    # A sus switch started while the plant waits for its road or controller waited 3 s.
    run = Tripped()
    sent = len(run.diagnostics.sent)
    run.report.waiting()              # the handshake's, every 100 ms
    assert len(run.diagnostics.sent) == sent
    run.report.new_reader()
    run.report.waiting()
    assert [type(status) for status in run.diagnostics.sent[sent]] == [ControllerStatus]
