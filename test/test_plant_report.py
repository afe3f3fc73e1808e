"""The plant's ``plant: loop`` status, built from its counters without DDS: what raises it to
WARN and what its message says."""

from sus.cli.up import loop_line
from sus.nodes.arbiter import Arbiter
from sus.nodes.plant_report import LoopCounters, loop_status
from sus.topics import ERROR, OK, WARN, parse

STEP_NS = 1_000_000


def status_of(counters, other_runs=''):
    """The LoopStatus the plant would publish with ``counters``, parsed back."""
    arbiter = Arbiter(STEP_NS, 3, 1.0, current_max_A=2.0, lockstep=False)
    return parse(loop_status('plant', 'realtime', counters, arbiter, STEP_NS / 1e9, None,
                             other_runs))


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


def test_another_run_on_the_domain_is_an_error_named_first():
    counters = LoopCounters()
    counters.missed_steps = 2
    status = status_of(counters, 'suspension/state is published by /plant, /plant')
    assert status.level == ERROR
    assert status.message == ('another run on this ROS domain: suspension/state is published '
                              'by /plant, /plant, 2 missed steps')
    assert status.other_runs == 'suspension/state is published by /plant, /plant'
    assert status_of(counters).other_runs is None   # the key is there, empty
