"""The arbiter against the rules of docs/topics.md, one test (or more) per rule, without a
node: commands are offered and steps selected as the plant node does.

The rules, and the tests that hold each:

"damper/command"
  D1 the name must be the 8 corners once each, in any order .... test_names_in_any_order_*,
                                                                 test_malformed_commands_*
  D2 position: 8 currents, finite, in [0, current_max] ......... test_malformed_commands_*,
                                                                 test_currents_at_the_bounds_*
  D3 effort: empty or 8 finite values .......................... test_malformed_commands_*
  D4 the stamp a step time and not ahead of the plant ........... test_malformed_commands_*
  D5 rejected, counted (last reason kept), never integrated ..... test_a_rejected_command_*
  D5a the reason's text made when read, numbers plain ........... test_the_reason_of_a_rejection_*
  D6 applied from the next step on, held until a newer one ...... test_a_command_is_held_*
  D7 older than the one held: ignored, counted stale ............ test_an_older_command_*
  D8 so old it would trip the watchdog: ignored, counted late ... test_a_late_command_*
  D9 only the owner's applied, others ignored ................... test_a_stranger_*
"damper/applied"
  A1 names whose command it is, fail_safe while the fail-safe ... test_before_the_first_command_*,
                                                                 test_the_watchdog_trips_*
"Controllers"
  O1 none named: the first sender owns the dampers, followed at once test_the_first_sender_*
  O2 anyone else is ignored, counted, never applied: starting later,
     or while the fail-safe is applied ......................... test_a_stranger_*
  O3 a named owner: only its commands, whoever sends first ...... test_a_named_owner_*
  O4 handed over: make before break, the new owner followed at its
     first command answering the newest state, from the next step test_make_before_break_*
  O5 ... or where its newest answers a later state .............. test_the_newer_command_*
  O6 its late first commands: not applied, it stays pending ..... test_late_first_commands_*
  O7 the outgoing owner ignored once the new one is followed .... test_make_before_break_*
  O8 no step mixes two controllers .............................. test_no_step_mixes_*
  O9 break before make: the last command held, then the
     fail-safe, until the new owner commands .................... test_break_before_make_*
  O10 after a fail-safe, control goes back to the owner alone ... test_a_stranger_*,
                                                                 test_control_resumes_*
  O11 a second writer under the owner's name: its command for a
      state already answered is not applied, counted, an event;
      the same answer again is stale ............................ test_a_second_writer_*
  O12 a relative name, of the owner or in a frame_id, is in the
      plant's namespace ......................................... test_a_relative_name_*
  O13 whether the owner has commanded since it was handed over .. test_owner_heard_*
  O14 under the owner's (or the followed one's) name from a writer
      of another node: never applied, counted, an event once;
      a writer not named yet taken at its frame_id, counted ..... test_a_writer_of_another_node_*
  O15 the first to command (none named) is bound to its writer's
      node, whatever its frame_id ............................... test_the_first_sender_is_bound_*
"Swap gap"
  G1 a swap completes at the first step with a fresh command of
     the new controller (previous state in real time, current
     in lockstep) ............................................... test_make_before_break_*,
                                                                 test_lockstep_swap_*
  G2 its gap: the steps before it without a fresh command ....... test_break_before_make_*,
                                                                 test_the_newer_command_*
  G3 the part before the new one was first heard, apart ......... test_break_before_make_*,
                                                                 test_the_newer_command_*
  G4 swaps, last swap (/a -> /b at step k, gap g steps), largest  test_largest_swap_gap_*
"Watchdog"
  W1 the age of the newest command: 1 is normal in real time, 0
     in lockstep ................................................ test_the_watchdog_trips_*,
                                                                 test_lockstep_ages_*,
                                                                 test_lockstep_commands_*
  W2 above watchdog_timeout_steps the fail-safe current at once . test_the_watchdog_trips_*
  W3 whatever the cause, given: no command, too late, rejected .. test_the_fail_safe_cause_*
  W4 before the first command, the fail-safe current ............ test_before_the_first_command_*
  W5 control resumes at the first step with a recent command,
     from the one followed or the owner taking over ............ test_control_resumes_*,
                                                                 test_break_before_make_*
  W6 fail-safe events, steps and the last one counted ........... test_control_resumes_*
"/diagnostics"
  L1 latency: from state k out to the command answering it ...... test_latency_*
  E1 each follow, swap, trip and resumption an event, not a log . test_events_*
  N1 nothing before the run is counted .......................... test_start_run_*
"""

import math
import re

import numpy as np
import pytest

from sus.nodes.arbiter import (
    APPLIED,
    DUPLICATE,
    FOLLOW,
    HANDOVER,
    IGNORED,
    IMPERSONATED,
    LATE,
    OWNER,
    PENDING,
    REJECTED,
    RESUME,
    SPOOFED,
    STALE,
    SWAP,
    TRIP,
    Arbiter,
    Rejection,
)
from sus.topics import CORNER_NAMES, FAIL_SAFE_FRAME

STEP_NS = 1_000_000
WATCHDOG = 3
FAIL_SAFE_A = 1.5
A, B = '/a', '/b'


class Run:
    """An arbiter driven as the plant node drives it: state k out, step k, then commands."""

    def __init__(self, lockstep=False, owner=''):
        self.now_ns = 0
        self.arbiter = Arbiter(STEP_NS, WATCHDOG, FAIL_SAFE_A, current_max_A=2.0,
                               lockstep=lockstep, owner=owner)
        self.k = -1
        self.applied = {}   # {k: (source, first current)}

    def state(self, k):
        self.k = k
        self.now_ns = 10 * STEP_NS + k * STEP_NS   # state k out at this time
        self.arbiter.state_sent(k, self.now_ns)

    def step(self):
        current, source = self.arbiter.select(self.k)
        self.applied[self.k] = (source, float(current[0]))
        assert np.all(current == current[0])   # one whole command, never mixed
        return source, float(current[0])

    def offer(self, source, answers, value=None, names=CORNER_NAMES, currents=None,
              efforts=(), stamp_ns=None, writer=None):
        if currents is None:
            currents = [current(source, answers) if value is None else value] * 8
        stamp_ns = answers * STEP_NS if stamp_ns is None else stamp_ns
        return self.arbiter.offer(source, stamp_ns, list(names), currents, list(efforts),
                                  self.now_ns, writer)

    def steps(self, first, last, answers=None):
        """States first..last, each stepped, then answered as ``answers(k)`` says: a list of
        (source, step answered)."""
        outcomes = {}
        for k in range(first, last + 1):
            self.state(k)
            self.step()
            for source, step in (answers(k) if answers else ()):
                outcomes[source, k] = self.offer(source, step)
        return outcomes


def current(source, step):
    """The currents of ``source``'s answer to state ``step``: they say whose and which."""
    return {A: 0.5, B: 1.0, '/c': 0.2}.get(source, 0.1) + 1e-4 * step


def keeping_up(*sources):
    return lambda k: [(source, k) for source in sources]


@pytest.fixture
def run():
    return Run()


# damper/command --------------------------------------------------------------------------

def test_names_in_any_order_are_read_by_corner(run):
    run.state(0)
    values = [0.1 * i for i in range(8)]
    assert run.offer(A, 0, names=CORNER_NAMES[::-1], currents=values[::-1]) == APPLIED
    np.testing.assert_array_equal(run.arbiter.current, values)


@pytest.mark.parametrize('fields, reason', [
    (dict(names=CORNER_NAMES[:7]), 'name must list the 8 corners once each'),
    (dict(names=CORNER_NAMES[:7] + ['axle5_left']), 'name must list the 8 corners'),
    (dict(names=CORNER_NAMES[:7] + CORNER_NAMES[:1]), 'name must list the 8 corners'),
    (dict(currents=[0.5] * 7), r'position \(coil current\) must have 8 values, got 7'),
    (dict(currents=[math.nan] + [0.5] * 7), r'coil currents must be finite and in \[0, 2.0\] A'),
    (dict(currents=[math.inf] * 8), 'coil currents must be finite'),
    (dict(currents=[2.0001] * 8), 'coil currents must be finite'),
    (dict(currents=[-0.1] * 8), 'coil currents must be finite'),
    (dict(efforts=[0.0] * 3), r'effort \(force demand\) must be empty or 8 finite values'),
    (dict(efforts=[math.nan] * 8), 'effort'),
    (dict(stamp_ns=5 * STEP_NS + 1), f'stamp {5 * STEP_NS + 1} ns is not a plant step time'),
    (dict(stamp_ns=6 * STEP_NS), f'stamp {6 * STEP_NS} ns is ahead of the plant \\(step 5\\)'),
])
def test_malformed_commands_are_rejected_with_the_reason(run, fields, reason):
    run.state(5)
    assert run.offer(A, 5, **fields) == REJECTED
    counts = run.arbiter.counts
    assert (counts.received, counts.rejected) == (1, 1)
    assert re.match(reason, counts.last_rejection), counts.last_rejection


def test_currents_at_the_bounds_and_force_demands_are_accepted(run):
    run.state(0)
    assert run.offer(A, 0, currents=[0.0] * 4 + [2.0] * 4, efforts=[100.0] * 8) == APPLIED
    assert run.arbiter.counts.rejected == 0


def test_a_rejected_command_is_never_integrated(run):
    run.steps(0, 4, keeping_up(A))
    held = run.arbiter.current.copy()
    run.state(5)
    assert run.offer(A, 5, currents=[math.nan] * 8) == REJECTED
    np.testing.assert_array_equal(run.arbiter.current, held)
    assert run.arbiter.command_step == 4
    assert run.step() == (A, current(A, 4))


def test_the_reason_of_a_rejection_is_text_made_when_read_with_plain_numbers(run):
    """The currents as the plant reads them, a numpy view on the message's bytes: their
    reason printed ``[np.float64(nan), ...]``, formatted (18 us) for each command rejected."""
    run.state(5)
    data = bytearray(np.array([math.nan, 0.5, 2.5] + [0.5] * 5).tobytes())
    currents = np.frombuffer(data)
    assert run.offer(A, 5, currents=currents) == REJECTED
    counts = run.arbiter.counts
    assert isinstance(counts.rejection, Rejection)   # not formatted in the loop
    data[:8] = np.array([1.0]).tobytes()   # the bytes reused: the reason kept its own copy
    assert counts.last_rejection == \
        'coil currents must be finite and in [0, 2.0] A, got [nan, 0.5, 2.5, 0.5, 0.5, 0.5, ' \
        '0.5, 0.5]'
    assert run.offer(A, 5, names=CORNER_NAMES[:7]) == REJECTED
    assert counts.last_rejection == f'name must list the 8 corners once each, got ' \
                                    f'{CORNER_NAMES[:7]}'


def test_a_command_is_held_and_applied_from_the_next_step_on(run):
    run.state(0)
    assert run.step() == (FAIL_SAFE_FRAME, FAIL_SAFE_A)
    run.offer(A, 0)
    for k in (1, 2):   # held: the watchdog allows 3 steps
        run.state(k)
        assert run.step() == (A, current(A, 0))
    run.offer(A, 2)
    run.state(3)
    assert run.step() == (A, current(A, 2))


def test_an_older_command_is_stale(run):
    run.steps(0, 5, keeping_up(A))
    assert run.offer(A, 4) == STALE
    assert run.arbiter.counts.stale == 1
    assert run.arbiter.command_step == 5


def test_a_late_command_is_ignored_and_counted(run):
    run.steps(0, 10, keeping_up(A))
    run.state(11)
    # Applied at step 12 it would answer a state 4 steps back: more than the watchdog.
    assert run.offer(A, 8) == LATE
    assert run.arbiter.counts.late == 1
    assert run.arbiter.counts.last_late == 'command for step 8 arrived at step 11: too late, ' \
                                           'ignored'


@pytest.mark.parametrize('lockstep, oldest', [(False, 8), (True, 7)])
def test_lockstep_ages_lack_the_real_time_delay(lockstep, oldest):
    # At state 10 a command is applied at the next step in real time, at this one in
    # lockstep: the oldest it may answer is one step older in lockstep.
    run = Run(lockstep)
    run.state(10)
    assert run.offer(A, oldest - 1) == LATE
    assert run.offer(A, oldest) == APPLIED


def test_lockstep_commands_answering_the_current_state_are_fresh():
    run = Run(lockstep=True)
    for k in range(10):   # lockstep: state k, its answer, then step k
        run.state(k)
        run.offer(A, k)
        assert run.step() == (A, current(A, k))
    run.state(10)
    run.step()
    run.state(14)   # the last answer, for state 9, is now 5 steps old: trips
    assert run.step() == (FAIL_SAFE_FRAME, FAIL_SAFE_A)


# damper/applied and the watchdog ---------------------------------------------------------

def test_before_the_first_command_the_fail_safe_current_is_applied(run):
    for k in range(20):
        run.state(k)
        assert run.step() == (FAIL_SAFE_FRAME, FAIL_SAFE_A)
    assert run.arbiter.counts.fail_safe_events == 0   # no trip: nothing to trip from
    assert run.arbiter.source is None


def test_the_watchdog_trips_at_the_first_step_above_the_timeout(run):
    run.steps(0, 10, keeping_up(A))   # the last answer is for state 10
    for k in range(11, 11 + WATCHDOG):
        run.state(k)
        assert run.step() == (A, current(A, 10)), k   # ages 1 (normal) to 3
    run.state(11 + WATCHDOG)
    assert run.step() == (FAIL_SAFE_FRAME, FAIL_SAFE_A)   # age 4
    arbiter = run.arbiter
    assert arbiter.fail_safe_since == 11 + WATCHDOG == arbiter.command_step + WATCHDOG + 1
    assert arbiter.counts.fail_safe_events == 1


@pytest.mark.parametrize('fault, cause', [
    ('none', "no command from '/a'"),
    ('late', "commands from '/a' arrive too late"),
    ('rejected', "commands from '/a' rejected (stamp 13000001 ns is not a plant step time)"),
])
def test_the_fail_safe_cause_says_why(run, fault, cause):
    run.steps(0, 10, keeping_up(A))
    for k in range(11, 16):
        run.state(k)
        run.step()
        if fault == 'late':
            run.offer(A, k - 5)
        elif fault == 'rejected':
            run.offer(A, k, stamp_ns=k * STEP_NS + 1)
    assert run.arbiter.fail_safe_cause == \
        f'{cause} for more than {WATCHDOG} steps (newest answers step 10)'


def test_control_resumes_at_the_first_step_with_a_recent_command(run):
    run.steps(0, 10, keeping_up(A))
    run.steps(11, 20)   # quiet: trips at 14
    run.offer(A, 20)
    run.state(21)
    assert run.step() == (A, current(A, 20))
    arbiter = run.arbiter
    assert arbiter.fail_safe_since is None and arbiter.fail_safe_cause == ''
    assert arbiter.counts.fail_safe_steps == 7   # steps 14..20
    assert arbiter.counts.last_fail_safe == \
        "steps 14..20: no command from '/a' for more than 3 steps (newest answers step 10)"


# Controllers -----------------------------------------------------------------------------

def test_the_first_sender_is_followed_at_once(run):
    run.state(0)
    assert run.offer('', 0) == APPLIED   # any frame_id, empty included
    run.state(1)
    assert run.step() == ('', current('', 0))
    assert run.arbiter.source == ''


def test_a_stranger_is_ignored_starting_later_and_through_a_fail_safe(run):
    run.steps(0, 2, keeping_up(A))
    outcomes = run.steps(3, 700, keeping_up(A, B))   # B starts later
    assert all(outcomes[B, k] == IGNORED for k in range(3, 701))
    assert all(run.applied[k] == (A, current(A, k - 1)) for k in range(3, 701))
    run.steps(701, 720, keeping_up(B))    # A stops: B alone, never applied
    assert run.applied[704] == (FAIL_SAFE_FRAME, FAIL_SAFE_A)
    assert all(run.applied[k][0] == FAIL_SAFE_FRAME for k in range(704, 721))
    run.steps(721, 722, keeping_up(A, B))   # A back: control goes back to it alone
    assert run.applied[722] == (A, current(A, 721))
    counts = run.arbiter.counts
    assert (counts.ignored, counts.swaps) == (698 + 20 + 2, 0)
    assert counts.last_ignored == "ignoring commands from '/b': the dampers are owned by '/a'"
    assert (counts.strangers, counts.last_stranger) == (counts.ignored, B)
    assert run.arbiter.source == run.arbiter.owner == A


def test_a_named_owner_is_the_only_one_applied_whoever_sends_first():
    run = Run(owner=B)
    outcomes = run.steps(0, 5, keeping_up(A))
    assert set(outcomes.values()) == {IGNORED} and run.arbiter.source is None
    assert all(run.applied[k] == (FAIL_SAFE_FRAME, FAIL_SAFE_A) for k in range(6))
    run.steps(6, 8, keeping_up(A, B))
    assert run.applied[8] == (B, current(B, 7))


@pytest.mark.parametrize('namespace, owner, frame_id, qualified', [
    ('/', 'controller', '/controller', '/controller'),
    ('/', '/controller', 'controller', '/controller'),
    ('/car', 'controller', '/car/controller', '/car/controller'),
    ('/car', 'ns/controller', 'ns/controller', '/car/ns/controller'),
])
def test_a_relative_name_is_in_the_plants_namespace(namespace, owner, frame_id, qualified):
    """As ROS resolves a relative node name; the owner is compared with commands' frame_id,
    so both are: ``owner: controller`` owns what /controller sends."""
    arbiter = Arbiter(STEP_NS, WATCHDOG, FAIL_SAFE_A, current_max_A=2.0, lockstep=False,
                      owner=owner, namespace=namespace)
    assert arbiter.owner == qualified
    arbiter.state_sent(0, 0)
    assert arbiter.offer(frame_id, 0, CORNER_NAMES, [0.5] * 8, [], 0) == APPLIED
    assert arbiter.source == qualified
    arbiter.hand_over('other')
    arbiter.hand_over(owner)
    assert [event.text for event in arbiter.drain_events()][-1] == \
        f"step 0: '{qualified}' owns the dampers from now on (was '{namespace.rstrip('/')}/other')"


def test_owner_heard_since_it_was_handed_the_dampers(run):
    run.steps(0, 2, keeping_up(A))
    assert run.arbiter.owner_heard
    run.arbiter.hand_over(B)
    run.state(3)
    run.offer(B, 3, currents=[math.nan] * 8)   # rejected: not heard
    run.offer('/c', 3)
    assert not run.arbiter.owner_heard
    run.offer(B, 3)
    assert run.arbiter.owner_heard


def test_a_second_writer_under_the_owners_name_is_caught(run):
    run.steps(0, 10, keeping_up(A))
    run.state(11)
    run.step()
    assert run.offer(A, 11) == APPLIED
    assert run.offer(A, 11) == STALE   # the same answer again: harmless
    assert run.offer(A, 11, value=0.0) == DUPLICATE   # another one for the same state
    run.state(12)
    assert run.step() == (A, current(A, 11))   # the first one kept
    counts = run.arbiter.counts
    assert counts.duplicates == 1
    assert counts.last_duplicate == "two commands from '/a' answer step 11: a second " \
                                    "writer under its name; the first one kept"
    assert [e.kind for e in run.arbiter.drain_events()] == [FOLLOW, SPOOFED]


def test_make_before_break_swaps_at_the_first_answer_to_the_newest_state(run):
    run.steps(0, 29, keeping_up(A))
    run.state(30)
    run.step()
    run.arbiter.hand_over(B)
    assert run.offer(B, 29) == PENDING   # the state it held: behind A's
    assert run.offer(A, 30) == APPLIED
    assert run.offer(B, 30) == APPLIED   # the newest: B followed from the next step on
    assert run.arbiter.source == B
    outcomes = run.steps(31, 40, keeping_up(A, B))
    assert all(outcomes[A, k] == IGNORED for k in range(31, 41))   # O7
    assert all(run.applied[k] == (B, current(B, k - 1)) for k in range(31, 41))
    counts = run.arbiter.counts
    assert (counts.swaps, counts.last_swap) == (1, f'{A} -> {B} at step 31, gap 0 steps')
    assert (counts.swap_gap_last, counts.swap_gap_before_last) == (0, 0)
    # The outgoing one's last commands: ignored, but no stranger's.
    assert counts.ignored == 10 and counts.strangers == 0


def test_a_new_owner_that_never_commands_leaves_the_dampers_to_the_old_one(run):
    run.steps(0, 9, keeping_up(A))
    run.arbiter.hand_over(B)
    run.steps(10, 100, keeping_up(A))
    assert all(run.applied[k] == (A, current(A, k - 1)) for k in range(10, 101))
    assert run.arbiter.source == A and run.arbiter.owner == B


def test_the_newer_command_of_the_incoming_owner_is_applied_at_once(run):
    run.steps(0, 18, keeping_up(A))   # A's last answer: state 18
    run.arbiter.hand_over(B)
    run.state(19)
    run.step()
    run.state(20)
    run.step()
    assert run.offer(B, 19) == PENDING   # later than A's newest
    run.state(21)
    assert run.step() == (B, current(B, 19))   # taken at once
    run.offer(B, 21)
    run.state(22)
    assert run.step() == (B, current(B, 21))
    counts = run.arbiter.counts
    # Steps 20 and 21 went without a fresh command; step 20 before B was first heard.
    assert counts.last_swap == f'{A} -> {B} at step 22, gap 2 steps'
    assert (counts.swap_gap_last, counts.swap_gap_before_last) == (2, 1)


def test_late_first_commands_do_not_lock_the_new_owner_out(run):
    run.steps(0, 19, keeping_up(A))
    run.arbiter.hand_over(B)
    run.state(20)
    run.step()
    run.offer(A, 20)
    assert run.offer(B, 12) == LATE
    outcomes = run.steps(21, 24, lambda k: [(A, k), (B, k - 2)])
    assert all(outcomes[B, k] == PENDING for k in range(21, 25))
    run.steps(25, 30, keeping_up(A, B))
    assert all(run.applied[k][0] == A for k in range(1, 26))
    assert all(run.applied[k] == (B, current(B, k - 1)) for k in range(26, 31))
    assert run.arbiter.counts.last_swap == f'{A} -> {B} at step 26, gap 0 steps'


def test_no_step_mixes_two_controllers(run):
    # A and B interleave their answers through a handover; Run.step checks that each step
    # applies one command's currents, whole.
    run.steps(0, 50, keeping_up(A))
    run.arbiter.hand_over(B)
    run.steps(51, 80, lambda k: [(B, k - 1), (A, k), (B, k)])
    sent = {(source, current(source, k)) for source in (A, B) for k in range(81)}
    assert all(applied in sent for applied in run.applied.values()
               if applied[0] != FAIL_SAFE_FRAME)
    assert run.arbiter.source == B


def test_break_before_make_fails_safe_until_the_new_owner_commands(run):
    run.steps(0, 10, keeping_up(A))   # A deactivated after answering state 10
    run.arbiter.hand_over(B)
    run.steps(11, 20)                 # the last command held until the watchdog trips
    assert run.applied[13] == (A, current(A, 10))
    assert run.applied[14] == (FAIL_SAFE_FRAME, FAIL_SAFE_A)
    assert run.offer(B, 20) == APPLIED   # followed at once: the fail-safe is applied
    run.state(21)
    assert run.step() == (B, current(B, 20))
    counts = run.arbiter.counts
    # Steps 12..20 without a fresh command, all of them before B was first heard (during
    # step 20).
    assert counts.last_swap == f'{A} -> {B} at step 21, gap 9 steps'
    assert (counts.swap_gap_last, counts.swap_gap_before_last) == (9, 9)
    assert run.arbiter.fail_safe_since is None


def test_lockstep_swap_completes_at_the_first_answer_to_the_current_state():
    run = Run(lockstep=True)
    for k in range(10):
        run.state(k)
        run.offer(A, k)
        run.step()
    run.state(10)
    run.arbiter.hand_over(B)
    assert run.offer(A, 10) == APPLIED
    assert run.offer(B, 10) == APPLIED   # answering the current state
    assert run.step() == (B, current(B, 10))
    assert run.arbiter.counts.last_swap == f'{A} -> {B} at step 10, gap 0 steps'


def test_largest_swap_gap_and_the_swaps_are_counted(run):
    run.steps(0, 10, keeping_up(A))
    run.arbiter.hand_over(B)
    run.steps(11, 20)
    run.steps(21, 600, keeping_up(B))      # break before make: gap 10
    run.arbiter.hand_over(A)
    run.steps(601, 605, keeping_up(B, A))  # make before break: gap 0
    counts = run.arbiter.counts
    assert counts.swaps == 2
    assert counts.swap_gap_max == 10 and counts.swap_gap_last == 0
    assert counts.last_swap == f'{B} -> {A} at step 602, gap 0 steps'


# Latency, events, the start of a run -----------------------------------------------------

def test_latency_runs_from_the_state_answered_to_the_command_received(run):
    assert run.offer(A, 0) == APPLIED   # before state 0 went out: no latency to give
    assert run.arbiter.latency_ns is None
    run.state(0)
    run.step()
    run.state(1)
    run.step()
    run.now_ns += 300_000
    assert run.offer(A, 1) == APPLIED
    assert run.arbiter.latency_ns == 300_000
    run.state(2)
    run.step()
    run.state(3)
    run.now_ns += 100_000   # answering state 2 after state 3 went out: late, and counted so
    assert run.offer(A, 2) == APPLIED
    assert run.arbiter.latency_ns == STEP_NS + 100_000


def test_events_say_what_happened_and_are_drained(run):
    run.steps(0, 10, keeping_up(A))
    run.steps(11, 15)
    run.arbiter.hand_over(B)
    run.steps(16, 16, keeping_up(B))
    run.steps(17, 18, keeping_up(B))
    events = run.arbiter.drain_events()
    assert [(event.kind, event.step, event.text) for event in events] == [
        (FOLLOW, 0, "step 0: following '/a'"),
        (TRIP, 14, "step 14: fail-safe 1.5 A: no command from '/a' for more than 3 steps "
                   '(newest answers step 10)'),
        (OWNER, 15, "step 15: '/b' owns the dampers from now on (was '/a')"),
        (HANDOVER, 16, "step 16: swapping from '/a' to '/b'"),
        (RESUME, 17, "step 17: control resumed by '/b' after 3 steps of fail-safe"),
        (SWAP, 17, f'swap {A} -> {B} at step 17, gap 5 steps'),
    ]
    assert run.arbiter.drain_events() == [] and run.arbiter.events == []


def test_start_run_counts_afresh_but_keeps_the_controller_followed(run):
    run.state(0)
    run.offer(A, 0, currents=[math.nan] * 8)
    run.offer(A, 0)
    run.arbiter.hand_over(B)
    run.offer(B, 0)   # handed over during the handshake: no swap counted
    run.arbiter.start_run()
    counts = run.arbiter.counts
    assert (counts.received, counts.rejected, counts.swaps) == (0, 0, 0)
    assert run.arbiter.source == B and run.arbiter.command_step == 0
    run.state(1)
    assert run.step() == (B, current(B, 0))
    assert run.arbiter.counts.swaps == 0   # the handshake's swap is not completed later


def test_a_writer_of_another_node_under_the_owners_name_is_caught():
    run = Run(owner=A)
    run.steps(0, 10, lambda k: [(A, k)])
    run.state(11)
    run.step()
    stray = '/stray1'
    assert run.offer(A, 11, value=2.0, writer=stray) == IMPERSONATED   # first: still not
    assert run.offer(A, 11, writer=A) == APPLIED
    assert run.offer(A, 11, value=1.9, writer=stray) == IMPERSONATED   # not a duplicate
    assert run.offer(A, 11, value=2.0, writer=stray, currents=[math.nan] * 8) == IMPERSONATED
    run.state(12)
    assert run.step() == (A, current(A, 11))
    counts = run.arbiter.counts
    assert (counts.impersonations, counts.duplicates, counts.rejected) == (3, 0, 0)
    assert counts.last_impersonation == "'/stray1' commands under the name '/a', not its " \
                                        "own: its commands are ignored"
    events = [e for e in run.arbiter.drain_events() if e.kind == SPOOFED]
    assert [e.text for e in events] == [f'step 11: {counts.last_impersonation}']
    run.arbiter.start_run()   # counted afresh, told once in all
    assert run.offer(A, 12, writer=stray) == IMPERSONATED
    assert run.arbiter.counts.impersonations == 1 and not run.arbiter.drain_events()
    # A writer the graph does not name yet is taken at its frame_id, and counted.
    assert run.offer(A, 12, value=0.25) == APPLIED
    assert run.arbiter.counts.unnamed == 1
    # Another name than the owner's or the followed one's: ignored, as any stranger.
    assert run.offer(B, 12, writer=stray) == IGNORED


def test_during_a_handover_the_followed_one_cannot_be_impersonated():
    run = Run(owner=A)
    run.steps(0, 10, lambda k: [(A, k)])
    run.arbiter.hand_over(B)
    run.state(11)
    run.step()
    assert run.offer(A, 11, value=2.0, writer=B) == IMPERSONATED   # B under A's name
    assert run.offer(B, 11, value=2.0, writer=A) == IMPERSONATED   # and A under B's
    assert run.offer(A, 11, writer=A) == APPLIED
    assert run.offer(B, 11, writer=B) == APPLIED
    run.state(12)
    assert run.step() == (B, current(B, 11))


def test_the_first_sender_is_bound_to_its_writers_node(run):
    run.state(0)
    assert run.offer('', 0, writer='/mine') == APPLIED   # any frame_id, empty included
    run.state(1)
    run.step()
    assert run.offer('', 1, value=2.0, writer='/other') == IMPERSONATED
    assert run.offer('', 1, writer='/mine') == APPLIED
    run.state(2)
    assert run.step() == ('', current('', 1))
    unbound = Run()   # its writer not named at first: bound once it is
    unbound.state(0)
    assert unbound.offer('/c', 0) == APPLIED
    unbound.state(1)
    assert unbound.offer('/c', 1, writer='/mine') == APPLIED
    assert unbound.offer('/c', 1, value=2.0, writer='/other') == IMPERSONATED
