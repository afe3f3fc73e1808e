"""The road interface, and roads made of a left and a right track driven over at a speed."""

import numpy as np

from sus_plant.corners import N_CORNERS
from sus_plant.params import ParameterError
from sus_plant.schema import parameter

#: Range of road heights [m]: half a metre each way is more than any road's and than the
#: suspension's travel (0.2 m); a bad entry (1000 m) is refused rather than driven over.
HEIGHT_RANGE = (-0.5, 0.5)


def speed_parameter(unset=False):
    """The schema field of a road's vehicle speed: up to 50 m/s (180 km/h), over an 8x8's
    top speed."""
    return parameter('m/s', (0.0, 50.0), 'vehicle speed over the road', changeable=True,
                     unset=unset)


class Road:
    """A road: ``heights(t)`` gives the height under each wheel [m] at time(s) t [s].

    For a scalar t the result has shape (8,); for an array of n times, (n, 8). Corner order
    is that of sus_plant.corners.CORNERS.
    """

    def heights(self, time_s):
        raise NotImplementedError


class TrackRoad(Road):
    """Two tracks (left, right) as functions of distance, met by each axle in turn.

    The front axle is at distance ``speed t`` along the track; axle a trails it by
    x_1 - x_a, so every axle sees the same track delayed by (x_1 - x_a) / speed.
    Subclasses implement ``track(distance_m) -> (n, 2)`` heights [m], left then right.
    """

    def __init__(self, axle_positions_m, speed_m_per_s):
        check_positive('speed_m_per_s', speed_m_per_s)
        self.speed_m_per_s = float(speed_m_per_s)
        axles = np.asarray(axle_positions_m, dtype=float)
        self._trail_m = axles[0] - axles

    def track(self, distance_m):
        raise NotImplementedError

    def heights(self, time_s):
        t = np.asarray(time_s, dtype=float)
        distance = self.speed_m_per_s * t.reshape(-1, 1) - self._trail_m
        # The tracks at each axle's distance, (n, axle, side): corners in order, as each
        # axle's left then right wheel.
        heights = self.track(distance.reshape(-1)).reshape(-1, N_CORNERS)
        return heights[0] if t.ndim == 0 else heights


def check_positive(name, value):
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not np.isfinite(value) \
            or value <= 0.0:
        raise ParameterError(f'{name} must be a finite number > 0, got {value!r}')


def check_finite(name, value):
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not np.isfinite(value):
        raise ParameterError(f'{name} must be a finite number, got {value!r}')
