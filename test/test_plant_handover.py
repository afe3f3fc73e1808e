"""The plant's handover rules, step by step, without DDS timing: commands are offered to the
plant's arbiter in the order a real-time run would bring them (state k out, step k with the
held command, then the answers that arrive before state k + 1).
"""

import pytest

from sus.nodes.arbiter import Arbiter
from sus.topics import CORNER_NAMES

STEP_NS = 1_000_000
A, B = '/outgoing', '/incoming'


@pytest.fixture
def arbiter():
    return Arbiter(STEP_NS, watchdog_steps=3, fail_safe_A=1.0, current_max_A=2.0,
                   lockstep=False)


def currents(source, step):
    """The currents of ``source``'s command answering state ``step``: they tell both apart."""
    return [(0.5 if source == A else 1.0) + 1e-3 * step] * len(CORNER_NAMES)


def run(arbiter, first, last, answers):
    """Steps ``first``..``last``; ``answers[k]``: the commands arriving during step k, as
    (source, step answered). Returns {k: (source, currents)} of what each step applied.
    The dampers are handed over to B as it is activated, as sus switch does.
    """
    applied = {}
    for k in range(first, last + 1):
        arbiter.state_sent(k, 0)
        current, source = arbiter.select(k)
        applied[k] = (source, float(current[0]))
        for source, step in answers.get(k, ()):
            if source == B:
                arbiter.hand_over(B)
            arbiter.offer(source, step * STEP_NS, CORNER_NAMES, currents(source, step), [], 0)
    return applied


def value(source, step):
    return currents(source, step)[0]


def swap(arbiter):
    counts = arbiter.counts
    return counts.last_swap, counts.swap_gap_last, counts.swap_gap_before_last


def steady(first, last, source=A):
    """Every state answered in time by ``source``."""
    return {k: [(source, k)] for k in range(first, last + 1)}


def test_make_before_break_costs_no_step(arbiter):
    answers = steady(0, 29)
    # Activated during step 20: at once the state it holds (19, late), then each new one.
    answers[20] = [(B, 19), (A, 20), (B, 20)]
    answers.update({k: [(A, k), (B, k)] for k in range(21, 30)})
    applied = run(arbiter, 0, 30, answers)
    assert applied[20] == (A, value(A, 19))
    # The step after B answered the newest state, B alone, and A's answers ignored.
    assert all(applied[k] == (B, value(B, k - 1)) for k in range(21, 31))
    assert swap(arbiter) == (f'{A} -> {B} at step 21, gap 0 steps', 0, 0)
    assert arbiter.counts.ignored == 9


def test_late_first_commands_do_not_lock_the_new_controller_out(arbiter):
    answers = steady(0, 29)
    # Its first answer far too late (the watchdog would trip on it), the next ones late.
    answers[20] = [(A, 20), (B, 12)]
    answers.update({k: [(A, k), (B, k - 2)] for k in range(21, 25)})
    answers.update({k: [(A, k), (B, k)] for k in range(25, 30)})
    applied = run(arbiter, 0, 30, answers)
    assert arbiter.counts.late == 1
    assert all(applied[k] == (A, value(A, k - 1)) for k in range(1, 26))
    assert all(applied[k] == (B, value(B, k - 1)) for k in range(26, 31))
    assert swap(arbiter) == (f'{A} -> {B} at step 26, gap 0 steps', 0, 0)


def test_outgoing_falling_behind_hands_over_to_the_newer_command(arbiter):
    answers = steady(0, 18)
    # A's last answer is for state 18; B's first, for 19, comes during step 20, and B is
    # in time from step 21 on.
    answers[20] = [(B, 19)]
    answers.update({k: [(B, k)] for k in range(21, 25)})
    applied = run(arbiter, 0, 25, answers)
    assert applied[19] == (A, value(A, 18))
    assert applied[20] == (A, value(A, 18))     # nothing newer yet: held (age 2)
    assert applied[21] == (B, value(B, 19))     # B's is the newer: taken at once
    assert all(applied[k] == (B, value(B, k - 1)) for k in range(22, 26))
    # Steps 20 and 21 went without a fresh command; step 20 before B was first heard.
    assert swap(arbiter) == (f'{A} -> {B} at step 22, gap 2 steps', 2, 1)
    assert arbiter.counts.fail_safe_events == 0
