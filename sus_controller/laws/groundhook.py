"""Groundhook: damp the wheel's absolute velocity as if hooked to the ground.

The ideal groundhook force on the wheel is -c_gnd v_u. The damper pushes the wheel with
+c v_r (v_r = v_s - v_u), so it can give that force only when -v_u v_r > 0.
"""

from dataclasses import dataclass

from numba import njit

from sus_controller.law import (
    DAMPING_RANGE,
    DEFLECTION_RATE,
    WHEEL_VELOCITY,
    DampingLaw,
    DampingRange,
    kernel_indices,
    ratio_damping,
)
from sus_plant.schema import parameter


@dataclass(frozen=True, kw_only=True)
class GroundhookParameters(DampingRange):
    groundhook_gain_N_s_per_m: float = parameter('N s/m', DAMPING_RANGE, 'groundhook gain '
                                                 'c_gnd on the wheel velocity', changeable=True)


GAIN, LOW, HIGH = kernel_indices(GroundhookParameters, 'groundhook_gain_N_s_per_m',
                                 'damping_min_N_s_per_m', 'damping_max_N_s_per_m')


@njit(cache=True, error_model='numpy')
def groundhook(measured, params, damping):
    gain, low, high = params[GAIN], params[LOW], params[HIGH]
    wheel, rate = measured[WHEEL_VELOCITY], measured[DEFLECTION_RATE]
    for i in range(damping.shape[0]):
        damping[i] = ratio_damping(-gain * wheel[i], rate[i], low, high)


class Groundhook(DampingLaw):
    """c = clip(-c_gnd v_u / v_r, c_min, c_max) where -v_u v_r > 0, else c_min [N s/m]."""

    name = 'groundhook'
    reads = ('wheel_velocity', 'deflection_rate')
    Parameters = GroundhookParameters
    ordered = (('damping_min_N_s_per_m', 'damping_max_N_s_per_m'),)
    kernel = staticmethod(groundhook)
