"""Hybrid skyhook-groundhook: a blend of both ideal forces (Ahmadian and Koo)."""

from dataclasses import dataclass

from numba import njit

from sus_controller.law import (
    CORNER_VELOCITY,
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
class HybridParameters(DampingRange):
    alpha: float = parameter('-', (0.0, 1.0), 'blend: 1 is skyhook, 0 is groundhook',
                             changeable=True)
    gain_N_s_per_m: float = parameter('N s/m', DAMPING_RANGE, 'gain G of the blended '
                                      'skyhook-groundhook demand', changeable=True)


ALPHA, GAIN, LOW, HIGH = kernel_indices(HybridParameters, 'alpha', 'gain_N_s_per_m',
                                        'damping_min_N_s_per_m', 'damping_max_N_s_per_m')


@njit(cache=True, error_model='numpy')
def hybrid(measured, params, damping):
    alpha, gain, low, high = params[ALPHA], params[GAIN], params[LOW], params[HIGH]
    body, wheel = measured[CORNER_VELOCITY], measured[WHEEL_VELOCITY]
    for i in range(damping.shape[0]):
        rate = measured[DEFLECTION_RATE, i]
        sky = body[i] if body[i] * rate > 0.0 else 0.0
        ground = -wheel[i] if -wheel[i] * rate > 0.0 else 0.0
        demand = gain * (alpha * sky + (1.0 - alpha) * ground)
        damping[i] = ratio_damping(demand, rate, low, high)


class Hybrid(DampingLaw):
    """Force demand G (alpha s_sky + (1 - alpha) s_gnd), realised where the damper can.

    s_sky = v_s where v_s v_r > 0 else 0 (the skyhook part), s_gnd = -v_u where
    -v_u v_r > 0 else 0 (the groundhook part); alpha = 1 is skyhook, 0 is groundhook.
    """

    name = 'hybrid'
    reads = ('corner_velocity', 'wheel_velocity', 'deflection_rate')
    Parameters = HybridParameters
    ordered = (('damping_min_N_s_per_m', 'damping_max_N_s_per_m'),)
    kernel = staticmethod(hybrid)
