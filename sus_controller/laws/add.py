"""Acceleration-driven damping (ADD), alone and mixed with skyhook (SH-ADD).

With a_s the body's absolute vertical acceleration at the mount, v_s its velocity and
v_r = v_s - v_u the extension rate: ADD (Savaresi, Silani, Bittanti 2005) is the two-state
law that minimises body acceleration without road preview, c_max where a_s v_r > 0. It
filters well above the body resonance, skyhook around it; SH-ADD (Savaresi and Spelta
2007) switches between them per corner by which of the two dominates, a frequency test
that needs no filter: a_s^2 - alpha^2 v_s^2 <= 0 where the motion is slower than alpha.
"""

from dataclasses import dataclass

from numba import njit

from sus_controller.law import (
    CORNER_ACCELERATION,
    CORNER_VELOCITY,
    DEFLECTION_RATE,
    DampingLaw,
    DampingRange,
    kernel_indices,
)
from sus_plant.schema import parameter


@dataclass(frozen=True, kw_only=True)
class AddParameters(DampingRange):
    pass


@dataclass(frozen=True, kw_only=True)
class SkyhookAddParameters(DampingRange):
    # From below the body modes (1 Hz: 7 rad/s) to above the wheel hop (13 Hz: 80 rad/s)
    # with a decade's margin each side.
    switching_frequency_rad_per_s: float = parameter(
        'rad/s', (0.1, 1000.0), 'sh_add: skyhook below it, ADD above', changeable=True)


ADD_LOW, ADD_HIGH = kernel_indices(AddParameters, 'damping_min_N_s_per_m',
                                   'damping_max_N_s_per_m')
SH_ADD_ALPHA, SH_ADD_LOW, SH_ADD_HIGH = kernel_indices(
    SkyhookAddParameters, 'switching_frequency_rad_per_s', 'damping_min_N_s_per_m',
    'damping_max_N_s_per_m')


@njit(cache=True, error_model='numpy')
def add(measured, params, damping):
    low, high = params[ADD_LOW], params[ADD_HIGH]
    acceleration, rate = measured[CORNER_ACCELERATION], measured[DEFLECTION_RATE]
    for i in range(damping.shape[0]):
        damping[i] = high if acceleration[i] * rate[i] > 0.0 else low


@njit(cache=True, error_model='numpy')
def skyhook_add(measured, params, damping):
    alpha, low, high = params[SH_ADD_ALPHA], params[SH_ADD_LOW], params[SH_ADD_HIGH]
    velocity, acceleration = measured[CORNER_VELOCITY], measured[CORNER_ACCELERATION]
    rate = measured[DEFLECTION_RATE]
    for i in range(damping.shape[0]):
        a, v = acceleration[i], velocity[i]
        if a * a - alpha * alpha * v * v <= 0.0:
            engaged = v * rate[i] > 0.0      # slow motion: skyhook
        else:
            engaged = a * rate[i] > 0.0      # fast motion: ADD
        damping[i] = high if engaged else low


class Add(DampingLaw):
    """ADD: c = c_max where a_s v_r > 0, else c_min [N s/m].

    a_s: body acceleration at the mount [m/s^2], v_r: extension rate [m/s].
    """

    name = 'add'
    reads = ('corner_acceleration', 'deflection_rate')
    Parameters = AddParameters
    ordered = (('damping_min_N_s_per_m', 'damping_max_N_s_per_m'),)
    kernel = staticmethod(add)


class SkyhookAdd(DampingLaw):
    """Mixed SH-ADD: c = c_max where

    (a_s^2 - alpha^2 v_s^2 <= 0 and v_s v_r > 0) or (a_s^2 - alpha^2 v_s^2 > 0 and a_s v_r > 0),

    else c_min [N s/m]. a_s [m/s^2] and v_s [m/s]: body acceleration and velocity at the
    mount, v_r: extension rate [m/s], alpha: the switching frequency [rad/s] between the
    skyhook (slower motion) and the ADD (faster motion) rules.
    """

    name = 'sh_add'
    reads = ('corner_velocity', 'corner_acceleration', 'deflection_rate')
    Parameters = SkyhookAddParameters
    ordered = (('damping_min_N_s_per_m', 'damping_max_N_s_per_m'),)
    kernel = staticmethod(skyhook_add)
