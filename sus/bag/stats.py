"""Per-topic recording statistics: count, bytes, rate and gaps in the header stamps.

A gap is detected from the stamps: the nominal period of a topic is the most common stamp
step over its first messages; a later step of k periods (k >= 2, to the nearest period)
means k - 1 missing messages. A stamp repeated is a message sent again (the plant repeats
state 0 and its first /clock tick until answered, and a lockstep state it asks again for).
Topics without a header stamp get counts and rates only, and so do topics whose stamps go
back (several publishers, as on /diagnostics, a restart, the road sending again from a
repeated tick): their steps say nothing about loss.
"""

from collections import Counter
from dataclasses import dataclass, field

#: Stamp steps used to learn a topic's nominal period.
LEARN_STEPS = 50
#: Steps are binned to this resolution to find the most common one [ns].
BIN_NS = 10_000


@dataclass
class TopicStats:
    """Running statistics of one topic (all times in ns)."""

    count: int = 0
    bytes: int = 0
    first_ns: int = 0
    last_ns: int = 0
    gaps: int = 0
    missing: int = 0
    backwards: int = 0
    period_ns: int = 0
    _last_stamp: int = None
    _steps: Counter = field(default_factory=Counter)

    def add(self, receive_ns, size, stamp_ns=None):
        """Account for one message of ``size`` bytes received at ``receive_ns``."""
        if not self.count:
            self.first_ns = receive_ns
        self.count += 1
        self.bytes += size
        self.last_ns = receive_ns
        if stamp_ns is None:
            return
        if self._last_stamp is not None:
            self._step(stamp_ns - self._last_stamp)
        self._last_stamp = stamp_ns

    def _step(self, step):
        if step == 0:
            return
        if step < 0:
            self.backwards += 1
        elif not self.period_ns:
            self._steps[round(step / BIN_NS)] += 1
            if sum(self._steps.values()) >= LEARN_STEPS:
                self._learn()
        elif step >= 1.5 * self.period_ns:
            self.gaps += 1
            self.missing += round(step / self.period_ns) - 1

    def _learn(self):
        self.period_ns = max(self._steps.most_common(1)[0][0] * BIN_NS, BIN_NS)
        for bin_, n in self._steps.items():  # the steps seen while learning
            if bin_ * BIN_NS >= 1.5 * self.period_ns:
                self.gaps += n
                self.missing += n * (round(bin_ * BIN_NS / self.period_ns) - 1)

    @property
    def sequential(self):
        """Whether the stamps form one sequence, so that gaps and missing mean lost messages:
        a period was learned and no stamp went back."""
        return bool(self.period_ns) and not self.backwards

    @property
    def rate_hz(self):
        """Mean receive rate over the recording [Hz]; 0 before two messages."""
        span = self.last_ns - self.first_ns
        return (self.count - 1) / span * 1e9 if self.count > 1 and span > 0 else 0.0


def table(stats, types):
    """Text table of {topic: TopicStats} with {topic: type}."""
    lines = [f'{"topic":<32} {"type":<36} {"count":>8} {"rate Hz":>9} {"MB":>8} '
             f'{"gaps":>5} {"missing":>8}']
    for topic in sorted(stats):
        s = stats[topic]
        gaps = f'{s.gaps:>5} {s.missing:>8}' if s.sequential else f'{"-":>5} {"-":>8}'
        lines.append(f'{topic:<32} {types.get(topic, ""):<36} {s.count:>8} {s.rate_hz:>9.1f} '
                     f'{s.bytes / 1e6:>8.2f} {gaps}')
    return '\n'.join(lines)
