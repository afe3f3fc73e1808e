"""Which controller's currents the plant steps with: the checks of a damper command, the
controller followed and the handover between two, the watchdog and its fail-safe current
(docs/topics.md, "damper/command", "Controllers" and "Watchdog").

No ROS here: the plant node hands over each command's fields (its sender, stamp, names,
currents, force demands) and asks, at each step, for the currents to step with. Nothing is
logged either, as a log call costs hundreds of microseconds in a 1 kHz loop: what happens
is kept as plain data, in counts, the latest fault of each kind, and ``events`` that the
node drains and reports after the step.
"""

import math
import time
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from sus.topics import CORNER_NAMES, FAIL_SAFE_FRAME
from sus_plant import N_CORNERS

CORNER_SET = frozenset(CORNER_NAMES)
# A controller whose commands start after this long without any is newly active: it takes
# over (make before break). Long enough that a controller lagging behind is not mistaken
# for one.
NEW_SILENCE_NS = 500_000_000

# What became of a command offered (Arbiter.offer).
APPLIED = 'applied'     # the newest command: held, and applied from the next step on
PENDING = 'pending'     # from the controller taking over, kept until it may be applied
STALE = 'stale'         # older than the one held: ignored
LATE = 'late'           # so old that, applied, it would trip the watchdog: ignored
IGNORED = 'ignored'     # from a controller not followed
REJECTED = 'rejected'   # malformed: never applied (Counts.last_rejection says why)

# Kinds of Event.
FOLLOW = 'follow'       # the first controller is followed
HANDOVER = 'handover'   # another controller is followed from now on
SWAP = 'swap'           # ... and a swap completed, with its gap
TRIP = 'trip'           # the watchdog tripped: the fail-safe current is applied
RESUME = 'resume'       # control resumed after the fail-safe


class Event(NamedTuple):
    """Something the arbiter did, for the node to report: ``text`` is its log line."""

    kind: str
    step: int
    text: str


@dataclass
class Counts:
    """The arbiter's account of a run, as /diagnostics reports it."""

    received: int = 0
    rejected: int = 0
    last_rejection: str = ''
    stale: int = 0
    late: int = 0
    last_late: str = ''
    ignored: int = 0
    last_ignored: str = ''
    swaps: int = 0
    last_swap: str = ''
    swap_gap_last: int = 0
    swap_gap_before_last: int = 0   # the part of it before the new controller was heard
    swap_gap_max: int = 0
    fail_safe_events: int = 0
    fail_safe_steps: int = 0
    last_fail_safe: str = ''


class Arbiter:
    """Decides, command by command and step by step, whose currents the plant applies.

    Parameters
    ----------
    step_ns : int
        The plant step [ns]; command stamps must be multiples of it.
    watchdog_steps : int
        The fail-safe current is applied at a step whose newest command answers a state
        more than this many steps back.
    fail_safe_A : float
        Coil current of every damper while no controller commands [A].
    current_max_A : float
        Largest coil current a command may ask for [A].
    lockstep : bool
        At step k the command answers state k in lockstep, k - 1 in real time.
    clock : callable
        Monotonic time [ns], for ``latency_ns``.

    Attributes
    ----------
    source : str or None
        The controller followed (its ``frame_id``), None before the first.
    command_step : int
        Step of the state the newest command held answers, -1 before the first.
    state_step : int
        Step of the newest state published (``state_sent``).
    fail_safe_since : int or None
        Step the watchdog tripped at, while the fail-safe current is applied.
    fail_safe_cause : str
        Why, while it is.
    latency_ns : int or None
        From sending the newest state to receiving the command applied last, if that
        command answers it (as the plant sees it); else None.
    counts : Counts
        The run's account (``start_run`` starts it afresh).
    events : list of Event
        What happened since ``drain_events`` last took them.
    """

    def __init__(self, step_ns, watchdog_steps, fail_safe_A, current_max_A, lockstep,
                 clock=time.monotonic_ns):
        self.step_ns = step_ns
        self.watchdog_steps = watchdog_steps
        self.fail_safe_current = np.full(N_CORNERS, fail_safe_A)
        self.current_max_A = current_max_A
        self._normal_age = 0 if lockstep else 1
        self._new_silence_steps = round(NEW_SILENCE_NS / step_ns)
        self._clock = clock
        self.current = np.zeros(N_CORNERS)   # the newest valid command, held until the next
        self.command_step = -1
        self.command_source = None           # the controller that sent it
        self.source = None
        self._heard = {}                     # {frame_id: step of its latest valid command}
        self._superseded = set()             # controllers swapped away from
        self._candidate = None               # one taking over, not yet answering in time,
        self._candidate_step = -1            # the step its newest command answers,
        self._candidate_current = np.zeros(N_CORNERS)   # and that command
        self.state_step = 0
        self.state_sent_ns = 0               # when state_step went out, 0 before any
        self.latency_ns = None
        self.events = []
        self.start_run()

    def start_run(self):
        """Count afresh, as the run starts: nothing before it is counted."""
        self.counts = Counts()
        self.fail_safe_since = None
        self.fail_safe_cause = ''
        self._swap_from = None       # the controller of a swap not yet completed
        self._incoming_since = 0     # step the newest controller to take over was first heard
        self._unfresh_steps = 0      # steps in a row stepped without a fresh command
        # The fault counts at the newest command applied: what went wrong since, if the
        # watchdog trips.
        self._late_seen = self._rejected_seen = 0

    def state_sent(self, k, sent_ns):
        """State ``k`` went out at ``sent_ns`` (monotonic): the newest a command may answer."""
        self.state_step = k
        self.state_sent_ns = sent_ns

    def drain_events(self):
        """The events since the last call, oldest first."""
        events, self.events = self.events, []
        return events

    # Commands ------------------------------------------------------------------------------

    def offer(self, source, stamp_ns, names, currents, efforts):
        """A command from ``source`` (its ``frame_id``) answering the state stamped
        ``stamp_ns``: ``currents`` [A] and ``efforts`` [N] in the order of ``names``.

        Returns what became of it: APPLIED, PENDING, STALE, LATE, IGNORED or REJECTED.
        """
        counts = self.counts
        counts.received += 1
        reason = self.check(names, currents, efforts, stamp_ns)
        if reason:
            counts.rejected += 1
            counts.last_rejection = reason
            return REJECTED
        k = stamp_ns // self.step_ns
        now = self.state_step
        newly_active = now - self._heard.get(source, -self._new_silence_steps - 1) \
            > self._new_silence_steps
        self._heard[source] = now
        if newly_active and self.source not in (None, source):
            # Its first commands may come late (it has just been activated): it stays the
            # one taking over until one comes in time.
            self._candidate, self._candidate_step = source, -1
            self._incoming_since = now
        if now + self._normal_age - k > self.watchdog_steps:
            counts.late += 1
            counts.last_late = f'command for step {k} arrived at step {now}: too late, ignored'
            return LATE
        if source != self.source:
            outcome = self._admit(source, k, newly_active, names, currents)
            if outcome is not None:
                return outcome
        if k < self.command_step:
            counts.stale += 1
            return STALE
        _read_currents(names, currents, self.current)
        self.command_step = k
        self.command_source = source
        self.latency_ns = self._clock() - self.state_sent_ns \
            if k == now and self.state_sent_ns else None
        return APPLIED

    def _admit(self, source, k, newly_active, names, currents):
        """A valid command answering state ``k`` from ``source``, not the one followed:
        None if ``source`` is followed from now on, else what became of the command.

        A controller takes over if none is followed, if it has just started commanding (as
        one just activated has), or if the one followed has gone quiet for longer than the
        watchdog allows and it is not one swapped away from (still active for a moment while
        a swap completes). Else it is a second active controller: ignored.
        """
        failing_over = self.fail_safe_since is not None and source not in self._superseded
        if not (self.source is None or newly_active or failing_over
                or source == self._candidate):
            self.counts.ignored += 1
            self.counts.last_ignored = f'ignoring commands from {source!r}: following ' \
                                       f'{self.source!r}, which started commanding later'
            return IGNORED
        if self.source is not None and not failing_over and k < self.state_step:
            # Make before break: the controller followed keeps the plant until the new one
            # answers the newest state, or until a step where the new one's command is the
            # fresher (the old one falling behind during the handover): the handover itself
            # costs no step.
            if source != self._candidate or k > self._candidate_step:
                self._candidate = source
                self._candidate_step = k
                _read_currents(names, currents, self._candidate_current)
            return PENDING
        self._candidate = None
        self._follow(source)
        return None

    def check(self, names, currents, efforts, stamp_ns):
        """Why the command cannot be applied, or '' if it can."""
        if names != CORNER_NAMES and (len(names) != N_CORNERS or set(names) != CORNER_SET):
            return f'name must list the {N_CORNERS} corners once each, got {list(names)}'
        if len(currents) != N_CORNERS:
            return f'position (coil current) must have {N_CORNERS} values, got {len(currents)}'
        if not all(0.0 <= current <= self.current_max_A for current in currents):
            return f'coil currents must be finite and in [0, {self.current_max_A}] A, ' \
                   f'got {list(currents)}'
        if len(efforts) not in (0, N_CORNERS) or not all(map(math.isfinite, efforts)):
            return f'effort (force demand) must be empty or {N_CORNERS} finite values'
        if stamp_ns % self.step_ns:
            return f'stamp {stamp_ns} ns is not a plant step time'
        if stamp_ns // self.step_ns > self.state_step:
            return f'stamp {stamp_ns} ns is ahead of the plant (step {self.state_step})'
        return ''

    def _follow(self, name):
        self._superseded.discard(name)
        if self.source is not None:
            self._superseded.add(self.source)
            self._swap_from = self.source
            self._event(HANDOVER, f'swapping from {self.source!r} to {name!r}')
        else:
            self._event(FOLLOW, f'following {name!r}')
        self.source = name

    def _take_over(self):
        """Follow the candidate from its newest command on."""
        name = self._candidate
        self._candidate = None
        self._follow(name)
        self.current[:] = self._candidate_current
        self.command_step = self._candidate_step
        self.command_source = name

    # Steps ---------------------------------------------------------------------------------

    def select(self, k):
        """The currents to step from t_k with, and whose they are (a controller's name, or
        FAIL_SAFE_FRAME): the newest command, or the fail-safe current if there is none yet
        or the watchdog trips. The array returned is the arbiter's own: read, do not keep.
        """
        if self._candidate is not None and self._candidate_step > self.command_step:
            self._take_over()   # the followed one fell behind it
        counts = self.counts
        age = k - self.command_step
        if self.command_step < 0:
            current, source = self.fail_safe_current, FAIL_SAFE_FRAME
        elif age > self.watchdog_steps:
            if self.fail_safe_since is None:
                self._trip(k)
            current, source = self.fail_safe_current, FAIL_SAFE_FRAME
        else:
            if self.fail_safe_since is not None:
                self._resume(k)
            current, source = self.current, self.command_source
            self._late_seen, self._rejected_seen = counts.late, counts.rejected
        if self.fail_safe_since is not None:
            counts.fail_safe_steps += 1
        if self.command_step >= 0 and age <= self._normal_age:
            if self._swap_from is not None and self.command_source == self.source:
                self._swapped(k)
            self._unfresh_steps = 0
        else:
            self._unfresh_steps += 1
        return current, source

    def _trip(self, k):
        counts = self.counts
        if counts.late > self._late_seen:
            cause = f'commands from {self.source!r} arrive too late'
        elif counts.rejected > self._rejected_seen:
            cause = f'commands from {self.source!r} rejected ({counts.last_rejection})'
        else:
            cause = f'no command from {self.source!r}'
        self.fail_safe_since = k
        counts.fail_safe_events += 1
        self.fail_safe_cause = f'{cause} for more than {self.watchdog_steps} steps ' \
                               f'(newest answers step {self.command_step})'
        self._event(TRIP, f'fail-safe {self.fail_safe_current[0]:g} A: {self.fail_safe_cause}',
                    k)

    def _resume(self, k):
        self.counts.last_fail_safe = f'steps {self.fail_safe_since}..{k - 1}: ' \
                                     f'{self.fail_safe_cause}'
        self._event(RESUME, f'control resumed by {self.command_source!r} after '
                            f'{k - self.fail_safe_since} steps of fail-safe', k)
        self.fail_safe_since = None
        self.fail_safe_cause = ''

    def _swapped(self, k):
        """A swap completes at the first step with a fresh command of the new controller;
        its gap is the number of steps before it that went without a fresh command.
        """
        counts = self.counts
        gap = self._unfresh_steps
        counts.swaps += 1
        counts.swap_gap_last = gap
        # The part of the gap before the new controller was first heard: the outgoing one
        # falling behind, or stopping first (break before make).
        counts.swap_gap_before_last = max(0, gap - (k - 1 - self._incoming_since))
        counts.swap_gap_max = max(counts.swap_gap_max, gap)
        counts.last_swap = f'{self._swap_from} -> {self.source} at step {k}, gap {gap} steps'
        self._swap_from = None
        self.events.append(Event(SWAP, k, f'swap {counts.last_swap}'))

    def _event(self, kind, what, k=None):
        """Record ``what`` happened at step ``k`` (the newest state's by default)."""
        k = self.state_step if k is None else k
        self.events.append(Event(kind, k, f'step {k}: {what}'))


def _read_currents(names, currents, out):
    """The coil currents of a checked command into ``out``, in the order of CORNER_NAMES."""
    if names == CORNER_NAMES:
        out[:] = currents
    else:
        out[:] = [currents[names.index(corner)] for corner in CORNER_NAMES]
