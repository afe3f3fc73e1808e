"""Skyhook laws: damp the body's absolute velocity as if hooked to the sky.

With v_s the body's absolute velocity at the mount and v_r = v_s - v_u the extension rate,
the ideal skyhook force on the body is -c_sky v_s; the damper can give it only when
v_s v_r > 0.
"""

from dataclasses import dataclass

from numba import njit

from sus_controller.law import (
    CORNER_VELOCITY,
    DAMPING_RANGE,
    DEFLECTION_RATE,
    DampingLaw,
    DampingRange,
    kernel_indices,
    ratio_damping,
)
from sus_plant.schema import parameter


@dataclass(frozen=True, kw_only=True)
class OnOffSkyhookParameters:
    damping_high_N_s_per_m: float = parameter('N s/m', DAMPING_RANGE, 'damping where the '
                                              'skyhook force can be made', changeable=True)
    damping_low_N_s_per_m: float = parameter('N s/m', DAMPING_RANGE, 'damping elsewhere',
                                             changeable=True)


@dataclass(frozen=True, kw_only=True)
class ContinuousSkyhookParameters(DampingRange):
    skyhook_gain_N_s_per_m: float = parameter('N s/m', DAMPING_RANGE, 'skyhook gain c_sky on '
                                              'the body velocity', changeable=True)


ONOFF_HIGH, ONOFF_LOW = kernel_indices(OnOffSkyhookParameters, 'damping_high_N_s_per_m',
                                       'damping_low_N_s_per_m')
SKYHOOK_GAIN, SKYHOOK_LOW, SKYHOOK_HIGH = kernel_indices(
    ContinuousSkyhookParameters, 'skyhook_gain_N_s_per_m', 'damping_min_N_s_per_m',
    'damping_max_N_s_per_m')


@njit(cache=True, error_model='numpy')
def onoff_skyhook(measured, params, damping):
    high, low = params[ONOFF_HIGH], params[ONOFF_LOW]
    velocity, rate = measured[CORNER_VELOCITY], measured[DEFLECTION_RATE]
    for i in range(damping.shape[0]):
        damping[i] = high if velocity[i] * rate[i] > 0.0 else low


@njit(cache=True, error_model='numpy')
def continuous_skyhook(measured, params, damping):
    gain, low, high = params[SKYHOOK_GAIN], params[SKYHOOK_LOW], params[SKYHOOK_HIGH]
    velocity, rate = measured[CORNER_VELOCITY], measured[DEFLECTION_RATE]
    for i in range(damping.shape[0]):
        damping[i] = ratio_damping(gain * velocity[i], rate[i], low, high)


class OnOffSkyhook(DampingLaw):
    """Paper eq. (1): c = c_high where v_s v_r > 0, else c_low [N s/m]."""

    name = 'onoff_skyhook'
    reads = ('corner_velocity', 'deflection_rate')
    Parameters = OnOffSkyhookParameters
    ordered = (('damping_low_N_s_per_m', 'damping_high_N_s_per_m'),)
    kernel = staticmethod(onoff_skyhook)


class ContinuousSkyhook(DampingLaw):
    """Paper eq. (2): c = clip(c_sky v_s / v_r, c_min, c_max) where v_s v_r > 0, else c_min.

    The damper then makes the skyhook force c_sky v_s whenever it can.
    """

    name = 'continuous_skyhook'
    reads = ('corner_velocity', 'deflection_rate')
    Parameters = ContinuousSkyhookParameters
    ordered = (('damping_min_N_s_per_m', 'damping_max_N_s_per_m'),)
    kernel = staticmethod(continuous_skyhook)
