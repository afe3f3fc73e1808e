"""A road changing while it is driven over: its parameters set at run time."""

import numpy as np

from sus_road.road import Road


class RoadChange(Road):
    """The road while it changes from ``old`` to ``new`` (both Roads): the heights blend
    from the one to the other over ``duration_s`` from ``start_s``, with a smoothstep weight,
    so that the surface never steps. A sine's amplitude set from 0.5 to -0.5 m at run time
    moved the road 0.95 m in one sample, which no tyre rides over.
    """

    def __init__(self, old, new, start_s, duration_s):
        self.old, self.new = old, new
        self.start_s, self.duration_s = start_s, duration_s

    @property
    def settled_s(self):
        """From when the road is ``new`` alone [s]."""
        return self.start_s + self.duration_s

    def heights(self, time_s):
        t = np.asarray(time_s, dtype=float)
        w = np.clip((t - self.start_s) / self.duration_s, 0.0, 1.0)
        w = (w * w * (3.0 - 2.0 * w))[..., np.newaxis]
        old = self.old.heights(time_s)
        return old + w * (self.new.heights(time_s) - old)


def settled(road, time_s):
    """A road equal to ``road`` from ``time_s`` on, without the changes settled by then:
    changes made faster than they settle nest, each evaluating the one before."""
    if not isinstance(road, RoadChange):
        return road
    if road.settled_s <= time_s:
        return road.new
    return RoadChange(settled(road.old, time_s), road.new, road.start_s, road.duration_s)
