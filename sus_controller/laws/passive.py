"""A passive damper emulated by the MR damper."""

from dataclasses import dataclass

from numba import njit

from sus_controller.law import DAMPING_RANGE, DampingLaw, kernel_indices
from sus_plant.schema import parameter


@dataclass(frozen=True, kw_only=True)
class PassiveParameters:
    damping_N_s_per_m: float = parameter('N s/m', DAMPING_RANGE, 'constant damping of the '
                                         'passive law', changeable=True)


(DAMPING,) = kernel_indices(PassiveParameters, 'damping_N_s_per_m')


@njit(cache=True, error_model='numpy')
def passive(measured, params, damping):
    for i in range(damping.shape[0]):
        damping[i] = params[DAMPING]


class Passive(DampingLaw):
    """Constant damping c [N s/m] at every corner: f = c v."""

    name = 'passive'
    reads = ('deflection_rate',)
    Parameters = PassiveParameters
    kernel = staticmethod(passive)
