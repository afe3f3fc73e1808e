"""Which controller's currents the plant steps with: the checks of a damper command, the
dampers' owner and the handover from one owner to the next, the watchdog and its fail-safe
current (docs/topics.md, "damper/command", "Controllers" and "Watchdog").

No ROS here: the plant node hands over each command's fields (its sender, stamp, names,
currents, force demands) and asks, at each step, for the currents to step with. Nothing is
logged either, as a log call costs hundreds of microseconds in a 1 kHz loop: what happens
is kept as plain data, in counts, the latest fault of each kind, and ``events`` that the
node drains and reports after the step.
"""

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from sus.topics import CORNER_NAMES, FAIL_SAFE_FRAME
from sus_plant import N_CORNERS

CORNER_SET = frozenset(CORNER_NAMES)

# What became of a command offered (Arbiter.offer).
APPLIED = 'applied'     # the newest command: held, and applied from the next step on
PENDING = 'pending'     # from the owner taking over, kept until it may be applied
STALE = 'stale'         # older than the one held: ignored
LATE = 'late'           # so old that, applied, it would trip the watchdog: ignored
IGNORED = 'ignored'     # from a controller that does not own the dampers
DUPLICATE = 'duplicate'  # a second command of the owner's name for one state: ignored
REJECTED = 'rejected'   # malformed: never applied (Counts.last_rejection says why)
IMPERSONATED = 'impersonated'   # under the name of the owner (or the one followed) by a
#                                 writer of another node: ignored

# Kinds of Event.
FOLLOW = 'follow'       # the first controller is followed
OWNER = 'owner'         # the dampers were handed over to another owner
HANDOVER = 'handover'   # the new owner is followed from now on
SPOOFED = 'spoofed'     # two writers command under the owner's name, or a writer of
#                         another node does
SWAP = 'swap'           # ... and a swap completed, with its gap
TRIP = 'trip'           # the watchdog tripped: the fail-safe current is applied
RESUME = 'resume'       # control resumed after the fail-safe


class Rejection(NamedTuple):
    """Why a command was rejected: ``why`` with its ``{}`` filled by ``values`` when it is
    read (``str``), outside the loop. Formatting a command's 8 currents took 18 us, each time
    a stream of malformed commands was rejected; copying them takes 0.3 us.
    """

    why: str
    values: tuple = ()

    def __str__(self):
        return self.why.format(*(_plain(value) for value in self.values))


def _plain(value):
    """An array as a list of plain numbers (``[nan, 0.5]``, not ``[np.float64(nan), ...]``)."""
    return value.tolist() if isinstance(value, np.ndarray) else value


def qualified(name, namespace='/'):
    """``name`` fully qualified, as ROS resolves a relative node name: in ``namespace``. An
    absolute name, and the empty one (a frame_id of a controller of one's own), as given."""
    if not name or name.startswith('/'):
        return name
    return f'{namespace.rstrip("/")}/{name}'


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
    rejection: object = ''   # why the latest was rejected: a Rejection, or its text
    stale: int = 0
    late: int = 0
    last_late: str = ''
    ignored: int = 0
    last_ignored: str = ''
    # Of them, those of a controller never given the dampers (not a former owner's).
    strangers: int = 0
    last_stranger: str = ''
    duplicates: int = 0
    last_duplicate: str = ''
    impersonations: int = 0   # commands under the owner's name from another node's writer
    impersonator: str = ''    # the latest one's writer node, and the name it claimed
    impersonated: str = ''
    unnamed: int = 0          # commands whose writer the plant could not name (None)
    swaps: int = 0
    last_swap: str = ''
    swap_gap_last: int = 0
    swap_gap_before_last: int = 0   # the part of it before the new controller was heard
    swap_gap_max: int = 0
    fail_safe_events: int = 0
    fail_safe_steps: int = 0
    last_fail_safe: str = ''

    @property
    def last_rejection(self):
        """Why the latest rejected command was, as text: made as it is reported."""
        return str(self.rejection)

    @property
    def last_impersonation(self):
        """The latest impersonation, as text ('' if none): made as it is reported."""
        if not self.impersonations:
            return ''
        return f'{self.impersonator!r} commands under the name {self.impersonated!r}, ' \
               f'not its own: its commands are ignored'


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
    owner : str
        The controller owning the dampers (its ``frame_id``); empty: the first to command.
    namespace : str
        The plant's: a relative name, of the owner or in a ``frame_id``, is in it
        (``qualified``), so that ``controller`` and ``/controller`` are one controller.

    Attributes
    ----------
    owner : str or None
        The controller owning the dampers, None until one is named or commands.
    owner_heard : bool
        Whether the owner has sent a valid command since it was handed the dampers.
    source : str or None
        The controller followed (its ``frame_id``), None before the first: the owner, or
        during a handover the previous owner until the new one answers in time.
    command_step : int
        Step of the state the newest command held answers, -1 before the first.
    state_step : int
        Step of the newest state published (``state_sent``).
    fail_safe_since : int or None
        Step the watchdog tripped at, while the fail-safe current is applied.
    fail_safe_cause : str
        Why, while it is.
    latency_ns : int or None
        From sending a state to receiving the command applied last, which answers it (as
        the plant sees it; late ones included); None if that state was never sent.
    counts : Counts
        The run's account (``start_run`` starts it afresh).
    events : list of Event
        What happened since ``drain_events`` last took them.
    """

    def __init__(self, step_ns, watchdog_steps, fail_safe_A, current_max_A, lockstep, owner='',
                 namespace='/'):
        self.step_ns = step_ns
        self.watchdog_steps = watchdog_steps
        self.fail_safe_current = np.full(N_CORNERS, fail_safe_A)
        self.current_max_A = current_max_A
        self._normal_age = 0 if lockstep else 1
        self.current = np.zeros(N_CORNERS)   # the newest valid command, held until the next
        self.command_step = -1
        self.command_source = None           # the controller that sent it
        self.namespace = namespace
        self.owner = qualified(owner, namespace) or None
        # {controller name: the node whose writers may command under it}: a named owner is
        # a node's name; the first to command (none named) is bound to its writer's node.
        self._nodes = {self.owner: self.owner} if self.owner else {}
        self._owners = {self.owner}   # every controller given the dampers in the run
        self._impersonations_told = set()   # (writer, name claimed) of the events made
        self.source = None
        self.owner_heard = False
        self._candidate_step = -1            # the step the new owner's newest command
        self._candidate_current = np.zeros(N_CORNERS)   # answers, not yet applied, and it
        self._offered = np.zeros(N_CORNERS)
        self.state_step = 0
        # When each state a command may answer went out (no older one is applied).
        self._sent_ns = [0] * (watchdog_steps + 2)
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
        """State ``k`` went out at ``sent_ns``, on the clock of the commands' reception times
        (``offer``): the newest a command may answer."""
        self.state_step = k
        self._sent_ns[k % len(self._sent_ns)] = sent_ns

    def drain_events(self):
        """The events since the last call, oldest first."""
        events, self.events = self.events, []
        return events

    def hand_over(self, owner):
        """Make ``owner`` (a controller's ``frame_id``) the dampers' owner. The one followed
        keeps them until the new owner answers in time (make before break); from then on
        only the new owner's commands are applied."""
        owner = qualified(owner, self.namespace)
        if owner == self.owner:
            return
        self._event(OWNER, f'{owner!r} owns the dampers from now on (was {self.owner!r})')
        nodes = self._nodes   # the one followed keeps its node until the new owner is
        self._nodes = {name: nodes[name] for name in (self.owner, self.source) if name in nodes}
        self._nodes[owner] = owner
        self.owner = owner
        self._owners.add(owner)
        self.owner_heard = False
        self._candidate_step = -1

    # Commands ------------------------------------------------------------------------------

    def offer(self, source, stamp_ns, names, currents, efforts, received_ns, writer=None):
        """A command from ``source`` (its ``frame_id``) answering the state stamped
        ``stamp_ns``: ``currents`` [A] and ``efforts`` [N] in the order of ``names``,
        received at ``received_ns``, sent by a writer of node ``writer`` (its fully
        qualified name as the graph gives it; None: not named yet, taken at its frame_id).

        Returns what became of it: APPLIED, PENDING, STALE, LATE, IGNORED, DUPLICATE,
        IMPERSONATED or REJECTED.
        """
        if source[:1] != '/':
            source = qualified(source, self.namespace)   # as the owner's name is
        if writer is None:
            self.counts.unnamed += 1
        elif writer != source and (source == self.owner or source == self.source) \
                and self._impersonates(source, writer):
            return IMPERSONATED
        reason = self.check(names, currents, efforts, stamp_ns)
        if reason is not None:
            self.refuse(reason)
            return REJECTED
        counts = self.counts
        counts.received += 1
        k = stamp_ns // self.step_ns
        now = self.state_step
        if self.owner is None:
            self.owner = source   # none named: the first to command owns the dampers
            self._owners.add(source)
            if writer is not None:
                self._nodes[source] = writer
        if source not in (self.owner, self.source):
            counts.ignored += 1
            counts.last_ignored = f'ignoring commands from {source!r}: the dampers are ' \
                                  f'owned by {self.owner!r}'
            if source not in self._owners:   # not an outgoing controller's last ones
                counts.strangers += 1
                counts.last_stranger = source
            return IGNORED
        if source == self.owner and not self.owner_heard:
            self.owner_heard = True
            self._incoming_since = now
        if now + self._normal_age - k > self.watchdog_steps:
            counts.late += 1
            counts.last_late = f'command for step {k} arrived at step {now}: too late, ignored'
            return LATE
        if source != self.source:
            outcome = self._admit(source, k, names, currents)
            if outcome is not None:
                return outcome
        if k < self.command_step:
            counts.stale += 1
            return STALE
        if k == self.command_step and source == self.command_source:
            # A controller answers each state once; the same answer again is harmless (a
            # repeated state 0, the plant waiting to start), another one is a second writer
            # under its name.
            _read_currents(names, currents, self._offered)
            if np.array_equal(self._offered, self.current):
                counts.stale += 1
                return STALE
            counts.duplicates += 1
            counts.last_duplicate = f'two commands from {source!r} answer step {k}: a ' \
                                    f'second writer under its name; the first one kept'
            if counts.duplicates == 1:
                self._event(SPOOFED, counts.last_duplicate)
            return DUPLICATE
        _read_currents(names, currents, self.current)
        self.command_step = k
        self.command_source = source
        sent_ns = self._sent_ns[k % len(self._sent_ns)]
        self.latency_ns = received_ns - sent_ns if sent_ns else None
        return APPLIED

    def _impersonates(self, name, writer):
        """Whether a writer of node ``writer`` commanding under ``name`` (the owner's, or
        the one followed) is not the node of that name: then counted, an event the first
        time this writer claims this name (the run started afresh or not), and True."""
        node = self._nodes.get(name)
        if node is None:   # the first to command, its writer named only now
            self._nodes[name] = node = writer
        if writer == node:
            return False
        counts = self.counts
        counts.received += 1
        counts.impersonations += 1
        if writer != counts.impersonator or name != counts.impersonated:
            counts.impersonator, counts.impersonated = writer, name
            if (writer, name) not in self._impersonations_told:   # told once, in all
                self._impersonations_told.add((writer, name))
                self._event(SPOOFED, counts.last_impersonation)
        return True

    def refuse(self, reason):
        """A command rejected for ``reason`` (a Rejection, or its text): counted (received,
        rejected), never applied. Also for one that could not be read at all (its bytes are
        not a JointState's)."""
        counts = self.counts
        counts.received += 1
        counts.rejected += 1
        counts.rejection = reason

    def _admit(self, owner, k, names, currents):
        """A valid command answering state ``k`` from the owner, not yet followed: None if
        it is followed from now on, else what became of the command.

        Make before break: the controller followed keeps the plant until the owner answers
        the newest state, or until a step where the owner's command is the fresher (the
        old one falling behind during the handover): the handover itself costs no step. With
        none followed, or the fail-safe applied, the owner is followed at once.
        """
        if self.source is not None and self.fail_safe_since is None and k < self.state_step:
            if k > self._candidate_step:
                self._candidate_step = k
                _read_currents(names, currents, self._candidate_current)
            return PENDING
        self._follow(owner)
        return None

    def check(self, names, currents, efforts, stamp_ns):
        """Why the command cannot be applied (a Rejection: its text is made when read, not
        here in the loop), or None if it can."""
        if names != CORNER_NAMES and (len(names) != N_CORNERS or set(names) != CORNER_SET):
            return Rejection(f'name must list the {N_CORNERS} corners once each, got {{}}',
                             (list(names),))
        if len(currents) != N_CORNERS:
            return Rejection(f'position (coil current) must have {N_CORNERS} values, got {{}}',
                             (len(currents),))
        if not all(0.0 <= current <= self.current_max_A for current in currents):
            return Rejection('coil currents must be finite and in [0, {}] A, got {}',
                             (self.current_max_A, np.array(currents, dtype=float)))
        if len(efforts) not in (0, N_CORNERS) or not all(map(math.isfinite, efforts)):
            return Rejection(f'effort (force demand) must be empty or {N_CORNERS} finite values')
        if stamp_ns % self.step_ns:
            return Rejection('stamp {} ns is not a plant step time', (stamp_ns,))
        if stamp_ns // self.step_ns > self.state_step:
            return Rejection('stamp {} ns is ahead of the plant (step {})',
                             (stamp_ns, self.state_step))
        return None

    def _follow(self, name):
        self._candidate_step = -1
        if self.source is not None:
            self._swap_from = self.source
            self._event(HANDOVER, f'swapping from {self.source!r} to {name!r}')
        else:
            self._event(FOLLOW, f'following {name!r}')
        self.source = name

    def _take_over(self):
        """Follow the owner from its newest command on."""
        step = self._candidate_step
        self._follow(self.owner)
        self.current[:] = self._candidate_current
        self.command_step = step
        self.command_source = self.owner

    # Steps ---------------------------------------------------------------------------------

    def select(self, k):
        """The currents to step from t_k with, and whose they are (a controller's name, or
        FAIL_SAFE_FRAME): the newest command, or the fail-safe current if there is none yet
        or the watchdog trips. The array returned is the arbiter's own: read, do not keep.
        """
        if self.owner != self.source and self._candidate_step > self.command_step:
            self._take_over()   # the followed one fell behind the owner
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
