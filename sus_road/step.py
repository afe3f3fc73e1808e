"""A step reaching the axles one after the other: the paper's step-climbing event."""

from dataclasses import dataclass

import numpy as np

from sus_plant.schema import parameter
from sus_road.road import HEIGHT_RANGE, Road, check_finite

AXLE = np.repeat(np.arange(4), 2)


@dataclass(frozen=True, kw_only=True)
class AxleStepParameters:
    height_m: float = parameter('m', HEIGHT_RANGE, 'height h of the step', changeable=True)
    start_s: float = parameter('s', (-3600.0, 3600.0), 'time t_0 at which axle 1 meets the '
                               'step', changeable=True)
    # 60 s: 6 m between axles at 0.1 m/s.
    axle_delay_s: float = parameter('s', (0.0, 60.0), 'delay dt of the step from one axle '
                                    'to the next (the paper: 2.5 s)', changeable=True)


class AxleStep(Road):
    """z_r,i(t) = h for t >= t_0 + a_i dt, else 0, with a_i = 0..3 the axle of wheel i.

    Its parameters are those of AxleStepParameters.
    """

    def __init__(self, height_m, start_s, axle_delay_s):
        for name, value in (('height_m', height_m), ('start_s', start_s),
                            ('axle_delay_s', axle_delay_s)):
            check_finite(name, value)
        self.height_m = float(height_m)
        self.arrival_s = float(start_s) + float(axle_delay_s) * AXLE

    def heights(self, time_s):
        t = np.asarray(time_s, dtype=float)
        return np.where(t[..., np.newaxis] >= self.arrival_s, self.height_m, 0.0)

    @classmethod
    def from_params(cls, axle_positions_m, **params):
        return cls(**params)
