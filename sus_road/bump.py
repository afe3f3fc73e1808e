"""A half-sine bump across the road, met by each axle in turn."""

from dataclasses import dataclass

import numpy as np

from sus_plant.schema import parameter
from sus_road.road import HEIGHT_RANGE, TrackRoad, check_finite, check_positive, speed_parameter


@dataclass(frozen=True, kw_only=True)
class HalfSineBumpParameters:
    height_m: float = parameter('m', HEIGHT_RANGE, 'height h of the bump', changeable=True)
    length_m: float = parameter('m', (0.0, 100.0), 'length L of the bump along the road',
                                changeable=True)
    speed_m_per_s: float = speed_parameter()
    start_m: float = parameter('m', (-1000.0, 1000.0), 'distance s_0 of the bump ahead of '
                               'axle 1 at t = 0', changeable=True)


class HalfSineBump(TrackRoad):
    """Both tracks: h sin(pi (s - s_0) / L) for s_0 <= s <= s_0 + L, else 0.

    Parameters
    ----------
    axle_positions_m : 4 floats
        Axle positions from the CG [m], front first.
    height_m, length_m, speed_m_per_s, start_m : float
        As in HalfSineBumpParameters.
    """

    def __init__(self, axle_positions_m, height_m, length_m, speed_m_per_s, start_m):
        super().__init__(axle_positions_m, speed_m_per_s)
        check_finite('height_m', height_m)
        check_positive('length_m', length_m)
        check_finite('start_m', start_m)
        self.height_m = float(height_m)
        self.length_m = float(length_m)
        self.start_m = float(start_m)

    def track(self, distance_m):
        s = (np.asarray(distance_m) - self.start_m) / self.length_m
        profile = np.where((s >= 0.0) & (s <= 1.0), self.height_m * np.sin(np.pi * s), 0.0)
        return np.column_stack([profile, profile])

    @classmethod
    def from_params(cls, axle_positions_m, **params):
        return cls(axle_positions_m, **params)
